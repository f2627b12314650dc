/* A host in C99 over libfacesculpt.so's ABI, as a game engine's character creator would be:
 * on the cpu into host arrays, then (CONSUMER_VULKAN) on a Vulkan device of its own, each a
 * nose-tip drag as a gesture, a bad op refused, the face read, a GLB and a session written.
 * Exits non-zero, saying why, on the first check that fails.
 *
 *   consumer MODEL.fsm SCRATCH_DIR */
#include <facesculpt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef CONSUMER_VULKAN
#include <vulkan/vulkan.h>
#endif

static int failures = 0;
#define CHECK(cond, ...)                                        \
  do {                                                          \
    if (!(cond)) {                                              \
      fprintf(stderr, "consumer: %s:%d: ", __FILE__, __LINE__); \
      fprintf(stderr, __VA_ARGS__);                             \
      fprintf(stderr, "\n");                                    \
      ++failures;                                               \
      return 1;                                                 \
    }                                                           \
  } while (0)

static const char* kBegin =
    "{\"op\": \"drag\", \"landmark\": \"nose_tip\", \"by\": [0, 0, 3], \"inner\": 15, \"outer\": 40}";
static const char* kMove =
    "{\"op\": \"drag\", \"landmark\": \"nose_tip\", \"by\": [0, 0, 6], \"inner\": 15, \"outer\": 40}";
static const char* kEnd =
    "{\"op\": \"drag\", \"landmark\": \"nose_tip\", \"by\": [0, 0, 8], \"inner\": 15, \"outer\": 40}";

/* RMS distance between two faces of V vertices (3 floats each). */
static double rms(const float* a, const float* b, uint32_t V) {
  double s = 0;
  for (uint32_t i = 0; i < 3 * V; ++i) s += (double)(a[i] - b[i]) * (a[i] - b[i]);
  return sqrt(s / V);
}

static int file_starts_with(const char* path, const char* magic) {
  char buf[8] = {0};
  FILE* f = fopen(path, "rb");
  if (!f) return 0;
  size_t n = fread(buf, 1, strlen(magic), f);
  fclose(f);
  return n == strlen(magic) && memcmp(buf, magic, n) == 0;
}

/* The gesture, a bad op and the outputs on `editor`; its face after the release in `face`. */
static int sculpt(fs_editor* editor, const fs_model* model, int poll, const char* dir, const char* tag, float* face) {
  const uint32_t V = fs_model_vertex_count(model);
  const int32_t nose = fs_model_landmark(model, "nose_tip");
  float* before = malloc(sizeof(float) * 3 * V);
  CHECK(before && fs_editor_face(editor, before, NULL, V) == FS_OK, "%s: face: %s", tag, fs_editor_last_error(editor));
  fs_report r;
  CHECK(fs_editor_apply(editor, kBegin, FS_GESTURE_BEGIN, &r) == FS_OK, "%s: begin: %s", tag,
        fs_editor_last_error(editor));
  CHECK(r.solved, "%s: the begin did not solve", tag);
  if (poll) { /* a frame loop that never blocks: submit, then poll once a "frame" */
    CHECK(fs_editor_submit(editor, kMove) == FS_OK, "%s: submit: %s", tag, fs_editor_last_error(editor));
    CHECK(fs_editor_apply(editor, kMove, FS_GESTURE_MOVE, NULL) == FS_ERROR_BUSY, "%s: apply while in flight", tag);
    fs_result p;
    while ((p = fs_editor_poll(editor, 0, &r)) == FS_NOT_READY) {}
    CHECK(p == FS_OK, "%s: poll: %s", tag, fs_editor_last_error(editor));
    CHECK(r.d2h_bytes <= 64, "%s: a gesture frame read %llu bytes back", tag, (unsigned long long)r.d2h_bytes);
  } else {
    CHECK(fs_editor_apply(editor, kMove, FS_GESTURE_MOVE, &r) == FS_OK, "%s: move: %s", tag,
          fs_editor_last_error(editor));
  }
  CHECK(fs_editor_apply(editor, kEnd, FS_GESTURE_END, &r) == FS_OK, "%s: end: %s", tag, fs_editor_last_error(editor));
  CHECK(fs_editor_face(editor, face, NULL, V) == FS_OK, "%s: face: %s", tag, fs_editor_last_error(editor));
  const double dz = face[3 * nose + 2] - before[3 * nose + 2];
  CHECK(dz > 5 && dz < 9, "%s: the nose tip moved %.2f mm forward for an 8 mm drag", tag, dz);
  /* A bad op: refused with a message naming it, nothing changed. */
  CHECK(fs_editor_apply(editor, "{\"op\": \"drag\", \"vertex\": -4, \"by\": [0, 0, 1]}", FS_GESTURE_WHOLE, NULL) ==
            FS_ERROR_INVALID_ARGUMENT,
        "%s: a drag of vertex -4 was not refused", tag);
  CHECK(strstr(fs_editor_last_error(editor), "vertex") != NULL, "%s: message '%s'", tag, fs_editor_last_error(editor));
  CHECK(fs_editor_apply(editor, "{not json", FS_GESTURE_WHOLE, NULL) == FS_ERROR_INVALID_ARGUMENT, "%s: bad JSON", tag);
  CHECK(fs_editor_face(editor, before, NULL, V) == FS_OK && rms(before, face, V) == 0,
        "%s: a refused op changed the face", tag);
  CHECK(fs_editor_face(editor, before, NULL, V - 1) == FS_ERROR_INVALID_ARGUMENT, "%s: a short buffer was accepted",
        tag);
  /* A GLB and a session; each reopened in a fresh editor gives the same face (the GLB through
   * its character code). */
  char glb[1024], path[1024];
  snprintf(glb, sizeof glb, "%s/%s.glb", dir, tag);
  CHECK(fs_editor_export(editor, glb) == FS_OK, "%s: export: %s", tag, fs_editor_last_error(editor));
  CHECK(file_starts_with(glb, "glTF"), "%s: %s is not a GLB", tag, glb);
  snprintf(path, sizeof path, "%s/%s.session", dir, tag);
  CHECK(fs_editor_save_session(editor, path) == FS_OK, "%s: save: %s", tag, fs_editor_last_error(editor));
  fs_editor* again = NULL;
  CHECK(fs_editor_create_cpu(model, 99, &again) == FS_OK, "%s: %s", tag, fs_last_error());
  CHECK(fs_editor_open_session(again, path) == FS_OK, "%s: open: %s", tag, fs_editor_last_error(again));
  CHECK(fs_editor_face(again, before, NULL, V) == FS_OK, "%s: face", tag);
  CHECK(rms(before, face, V) < 0.05, "%s: the reopened session is %.4f mm RMS away", tag, rms(before, face, V));
  CHECK(fs_editor_open_session(again, glb) == FS_OK, "%s: open the GLB: %s", tag, fs_editor_last_error(again));
  CHECK(fs_editor_face(again, before, NULL, V) == FS_OK, "%s: face", tag);
  CHECK(rms(before, face, V) < 0.05, "%s: the reopened GLB is %.4f mm RMS away", tag, rms(before, face, V));
  fs_editor_destroy(again);
  /* The expressions on the sculpted face: jawOpen drops the chin, eyeBlink_L moves the left
   * upper lid down, and a short buffer is refused. */
  const uint32_t E = fs_model_expression_count(model);
  CHECK(E == 53, "%s: %u expressions", tag, E);
  CHECK(fs_model_expression_name(model, E) == NULL, "%s: a name past the end", tag);
  float* shapes = malloc(sizeof(float) * 3 * V * E);
  CHECK(shapes && fs_editor_expressions(editor, shapes, (size_t)3 * V * E) == FS_OK, "%s: expressions: %s", tag,
        fs_editor_last_error(editor));
  CHECK(fs_editor_expressions(editor, shapes, (size_t)3 * V * E - 1) == FS_ERROR_INVALID_ARGUMENT, "%s: short buffer",
        tag);
  const int32_t chin = fs_model_landmark(model, "pogonion");
  for (uint32_t e = 0; e < E; ++e) {
    const float* d = shapes + (size_t)3 * V * e;
    if (strcmp(fs_model_expression_name(model, e), "jawOpen") == 0)
      CHECK(d[3 * chin + 1] < -10, "%s: jawOpen moves the chin %.2f mm down", tag, -d[3 * chin + 1]);
    if (strcmp(fs_model_expression_name(model, e), "mouthSmile_L") == 0)
      CHECK(d[3 * fs_model_landmark(model, "mouth_corner_l") + 0] > 1, "%s: mouthSmile_L pulls the left corner out",
            tag);
  }
  CHECK(fs_editor_face(editor, before, NULL, V) == FS_OK && rms(before, face, V) == 0, "%s: the face changed", tag);
  free(shapes);
  /* The whole character, as an engine that builds its own mesh reads it: the face's vertices
   * first and where fs_editor_face puts them, weights that sum to 1 over valid bones, MakeHuman's
   * 163 bones with the root first, and short buffers refused. */
  const uint32_t B = fs_model_bone_count(model);
  CHECK(B == 163, "%s: %u bones", tag, B);
  CHECK(fs_model_bone_parent(model, 0) == -1 && fs_model_bone_name(model, B) == NULL, "%s: bone table", tag);
  uint32_t CV = 0, CT = 0;
  CHECK(fs_editor_character_size(editor, &CV, &CT) == FS_OK && CV > V + 9000 && CT > 20000,
        "%s: character size %u, %u: %s", tag, CV, CT, fs_editor_last_error(editor));
  float* cpos = malloc(sizeof(float) * 3 * CV);
  float* cw = malloc(sizeof(float) * 4 * CV);
  uint16_t* cj = malloc(sizeof(uint16_t) * 4 * CV);
  uint32_t* ct = malloc(sizeof(uint32_t) * 3 * CT);
  float* ibm = malloc(sizeof(float) * 16 * B);
  CHECK(fs_editor_character(editor, cpos, ct, cj, cw, ibm, CV, CT, B) == FS_OK, "%s: character: %s", tag,
        fs_editor_last_error(editor));
  CHECK(rms(cpos, face, V) < 1e-4, "%s: the character's face is %.2e mm RMS from the face", tag, rms(cpos, face, V));
  for (uint32_t v = 0; v < CV; ++v) {
    const float sum = cw[4 * v] + cw[4 * v + 1] + cw[4 * v + 2] + cw[4 * v + 3];
    CHECK(sum > 0.999f && sum < 1.001f, "%s: vertex %u's weights sum to %f", tag, v, sum);
    for (int k = 0; k < 4; ++k) CHECK(cj[4 * v + k] < B, "%s: vertex %u names bone %u", tag, v, cj[4 * v + k]);
  }
  for (uint32_t t = 0; t < 3 * CT; ++t) CHECK(ct[t] < CV, "%s: triangle index %u out of range", tag, ct[t]);
  CHECK(ibm[15] == 1.0f && ibm[0] == 1.0f, "%s: inverse bind matrix 0", tag);
  CHECK(fs_editor_character(editor, cpos, NULL, NULL, NULL, NULL, CV - 1, 0, 0) == FS_ERROR_INVALID_ARGUMENT,
        "%s: a short vertex buffer was accepted", tag);
  free(cpos), free(cw), free(cj), free(ct), free(ibm);
  free(before);
  return 0;
}

#ifdef CONSUMER_VULKAN
static int validation_messages = 0;
static VKAPI_ATTR VkBool32 VKAPI_CALL on_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                 VkDebugUtilsMessageTypeFlagsEXT type,
                                                 const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  (void)severity, (void)type, (void)user;
  fprintf(stderr, "consumer: validation: %s\n", data->pMessage);
  ++validation_messages;
  return VK_FALSE;
}

/* The host's own instance (validation on when the layer is installed), device and queue. */
static int on_vulkan(const fs_model* model, const char* dir, const float* cpu_face) {
  const char* layer = "VK_LAYER_KHRONOS_validation";
  uint32_t n = 0;
  vkEnumerateInstanceLayerProperties(&n, NULL);
  VkLayerProperties* props = calloc(n ? n : 1, sizeof *props);
  vkEnumerateInstanceLayerProperties(&n, props);
  int validation = 0;
  for (uint32_t i = 0; i < n; ++i) validation |= strcmp(props[i].layerName, layer) == 0;
  free(props);
  const char* ext = VK_EXT_DEBUG_UTILS_EXTENSION_NAME;
  VkApplicationInfo app = {VK_STRUCTURE_TYPE_APPLICATION_INFO, NULL, "c consumer", 1, NULL, 0, VK_API_VERSION_1_2};
  VkInstanceCreateInfo ici = {
      VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO, NULL, 0, &app, validation ? 1u : 0u, &layer, validation ? 1u : 0u, &ext};
  VkInstance instance;
  CHECK(vkCreateInstance(&ici, NULL, &instance) == VK_SUCCESS, "vkCreateInstance");
  VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
  if (validation) {
    VkDebugUtilsMessengerCreateInfoEXT dci = {VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    dci.messageSeverity =
        VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    dci.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT;
    dci.pfnUserCallback = on_message;
    PFN_vkCreateDebugUtilsMessengerEXT create =
        (PFN_vkCreateDebugUtilsMessengerEXT)vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT");
    CHECK(create && create(instance, &dci, NULL, &messenger) == VK_SUCCESS, "debug messenger");
  }
  uint32_t count = 1;
  VkPhysicalDevice physical;
  VkResult er = vkEnumeratePhysicalDevices(instance, &count, &physical);
  CHECK((er == VK_SUCCESS || er == VK_INCOMPLETE) && count == 1, "no Vulkan device");
  uint32_t families = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical, &families, NULL);
  VkQueueFamilyProperties* fp = calloc(families, sizeof *fp);
  vkGetPhysicalDeviceQueueFamilyProperties(physical, &families, fp);
  uint32_t family = families;
  for (uint32_t i = 0; i < families && family == families; ++i)
    if (fp[i].queueFlags & VK_QUEUE_COMPUTE_BIT) family = i;
  free(fp);
  CHECK(family < families, "no compute queue");
  const float priority = 1;
  VkDeviceQueueCreateInfo qci = {VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO, NULL, 0, family, 1, &priority};
  VkDeviceCreateInfo dci = {VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO, NULL, 0, 1, &qci, 0, NULL, 0, NULL, NULL};
  VkDevice device;
  CHECK(vkCreateDevice(physical, &dci, NULL, &device) == VK_SUCCESS, "vkCreateDevice");
  VkQueue queue;
  vkGetDeviceQueue(device, family, 0, &queue);

  fs_vulkan_device host = {instance, physical, device, family, queue, (fs_get_instance_proc_addr)vkGetInstanceProcAddr};
  fs_editor* editor = NULL;
  CHECK(fs_editor_create_vulkan(model, 1, &host, &editor) == FS_OK, "create_vulkan: %s", fs_last_error());
  CHECK(strncmp(fs_editor_backend(editor), "vulkan (", 8) == 0, "backend '%s'", fs_editor_backend(editor));
  fs_face_buffer fb;
  CHECK(fs_editor_face_buffer(editor, &fb) == FS_OK && fb.buffer && fb.stride == 32 &&
            fb.size >= 32ull * fs_model_vertex_count(model),
        "face buffer");
  const uint32_t V = fs_model_vertex_count(model);
  float* face = malloc(sizeof(float) * 3 * V);
  if (sculpt(editor, model, 1, dir, "vulkan", face)) return 1;
  CHECK(rms(face, cpu_face, V) < 0.05, "the vulkan face is %.4f mm RMS from the cpu's", rms(face, cpu_face, V));
  fs_editor_destroy(editor);
  free(face);
  vkDestroyDevice(device, NULL);
  if (messenger) {
    PFN_vkDestroyDebugUtilsMessengerEXT destroy =
        (PFN_vkDestroyDebugUtilsMessengerEXT)vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT");
    destroy(instance, messenger, NULL);
  }
  vkDestroyInstance(instance, NULL);
  CHECK(validation_messages == 0, "%d validation messages", validation_messages);
  printf("consumer: vulkan ok (validation %s)\n", validation ? "on" : "not installed");
  return 0;
}
#endif

int main(int argc, char** argv) {
  if (argc != 3) return fprintf(stderr, "usage: consumer MODEL.fsm SCRATCH_DIR\n"), 2;
  CHECK(fs_version() == FS_MAKE_VERSION(FS_VERSION_MAJOR, FS_VERSION_MINOR, FS_VERSION_PATCH), "version %u",
        fs_version());
  fs_model* model = NULL;
  CHECK(fs_model_load("/nonexistent.fsm", &model) == FS_ERROR_IO && model == NULL, "a missing model loaded");
  CHECK(strstr(fs_last_error(), "nonexistent") != NULL, "message '%s'", fs_last_error());
  CHECK(fs_model_load(argv[1], &model) == FS_OK, "load: %s", fs_last_error());
  const uint32_t V = fs_model_vertex_count(model), T = fs_model_triangle_count(model);
  CHECK(V > 100 && T > 100 && fs_model_landmark(model, "nose_tip") >= 0, "model: %u vertices %u triangles", V, T);
  uint32_t* tris = malloc(sizeof(uint32_t) * 3 * T);
  CHECK(fs_model_triangles(model, tris, 3 * (size_t)T) == FS_OK, "triangles");
  for (uint32_t i = 0; i < 3 * T; ++i) CHECK(tris[i] < V, "triangle index %u out of range", tris[i]);
  free(tris);

  fs_editor* cpu = NULL;
  CHECK(fs_editor_create_cpu(model, 1, &cpu) == FS_OK, "create_cpu: %s", fs_last_error());
  CHECK(fs_editor_submit(cpu, kMove) == FS_ERROR_INVALID_ARGUMENT, "submit without a gesture on the cpu");
  float* cpu_face = malloc(sizeof(float) * 3 * V);
  if (sculpt(cpu, model, 0, argv[2], "cpu", cpu_face)) return 1;
  fs_editor_destroy(cpu);
  printf("consumer: cpu ok\n");
#ifdef CONSUMER_VULKAN
  if (on_vulkan(model, argv[2], cpu_face)) return 1;
#endif
  free(cpu_face);
  fs_model_destroy(model);
  return failures ? 1 : 0;
}
