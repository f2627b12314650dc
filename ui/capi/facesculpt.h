/* facesculpt's C ABI (docs/embedding.md#c): the one stable surface of libfacesculpt.so, for a
 * game engine's character creator or any host that loads a shared library (C99; no C++
 * exception or type crosses it). Opaque handles with create / destroy; every call returns an
 * fs_result, and a failed call leaves a one-line message naming what is wrong in the handle's
 * last error (and in this thread's fs_last_error(), for calls that have no handle yet).
 *
 *   fs_model* model;  fs_editor* editor;
 *   if (fs_model_load("face.fsm", &model) != FS_OK) die(fs_last_error());
 *   fs_editor_create_cpu(model, 1, &editor);                        // or _vulkan on the host's device
 *   fs_editor_apply(editor, "{\"op\": \"drag\", \"landmark\": \"nose_tip\", \"by\": [0, 0, 5]}",
 *                   FS_GESTURE_WHOLE, NULL);
 *   fs_editor_face(editor, positions, normals, vertex_count);      // #V x 3 floats each
 *
 * A handle belongs to one thread at a time. An editor keeps its own copy of the model: the
 * model may be destroyed once the editors made from it exist. */
#ifndef FACESCULPT_H
#define FACESCULPT_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The library is built with hidden symbols; these are its exports. */
#if defined(__GNUC__)
#define FS_API __attribute__((visibility("default")))
#else
#define FS_API
#endif

#define FS_VERSION_MAJOR 0
#define FS_VERSION_MINOR 1
#define FS_VERSION_PATCH 0
#define FS_MAKE_VERSION(major, minor, patch) (((uint32_t)(major) << 22) | ((uint32_t)(minor) << 12) | (uint32_t)(patch))

typedef enum fs_result {
  FS_OK = 0,
  FS_NOT_READY = 1,               /* fs_editor_poll: the solve is still running */
  FS_ERROR_INVALID_ARGUMENT = -1, /* a null pointer, a malformed or out-of-range op, a small buffer */
  FS_ERROR_IO = -2,               /* a file that cannot be read, parsed or written */
  FS_ERROR_SOLVE = -3,            /* the op's solve failed (it diverged, it raised the energy); nothing changed */
  FS_ERROR_BUSY = -4,             /* a solve is in flight: poll it first */
  FS_ERROR_DEVICE = -5,           /* Vulkan failed, or this build or editor has no Vulkan backend */
  FS_ERROR_INTERNAL = -6          /* out of memory, or a bug: the message says which */
} fs_result;

/* The library's version, FS_MAKE_VERSION(major, minor, patch), and as "major.minor.patch". */
FS_API uint32_t fs_version(void);
FS_API const char* fs_version_string(void);
/* The message of this thread's last failed call ("" if none). Valid until its next call. */
FS_API const char* fs_last_error(void);

/* ---- models ---- */
typedef struct fs_model fs_model;

FS_API fs_result fs_model_load(const char* path, fs_model** out);
FS_API void fs_model_destroy(fs_model* model); /* NULL is fine */
FS_API const char* fs_model_last_error(const fs_model* model);
FS_API uint32_t fs_model_vertex_count(const fs_model* model);
FS_API uint32_t fs_model_triangle_count(const fs_model* model); /* the faces, fan-triangulated */
/* 3 vertex indices per triangle into `indices` (capacity: in uint32 elements, >= 3 x count). */
FS_API fs_result fs_model_triangles(const fs_model* model, uint32_t* indices, size_t capacity);
/* The vertex of a named landmark ("nose_tip", ...), or -1. */
FS_API int32_t fs_model_landmark(const fs_model* model, const char* name);
/* The model's expression shapes (53 ARKit-named ones from a corpus with the ICT face; 0 without):
 * how many, and the name of one ("jawOpen", "eyeBlink_L", ...; NULL out of range). */
FS_API uint32_t fs_model_expression_count(const fs_model* model);
FS_API const char* fs_model_expression_name(const fs_model* model, uint32_t index);

/* ---- editors ---- */
typedef struct fs_editor fs_editor;

/* The host's Vulkan objects (a game engine's): the library adopts them and destroys none.
 * Handles as void*, so that this header needs no Vulkan headers: VkInstance, VkPhysicalDevice,
 * VkDevice and VkQueue are pointers. `get_instance_proc_addr` is the host's
 * vkGetInstanceProcAddr: every Vulkan function the library calls is loaded through it (the
 * library links no loader). The queue's family must support compute. */
typedef void (*fs_void_function)(void);
typedef fs_void_function (*fs_get_instance_proc_addr)(void* instance, const char* name);
typedef struct fs_vulkan_device {
  void* instance;
  void* physical_device;
  void* device;
  uint32_t queue_family;
  void* queue;
  fs_get_instance_proc_addr get_instance_proc_addr;
} fs_vulkan_device;

/* An editor at the model's mean face, `seed` for its random holds (sessions record it). */
FS_API fs_result fs_editor_create_cpu(const fs_model* model, uint64_t seed, fs_editor** out);
FS_API fs_result fs_editor_create_vulkan(const fs_model* model, uint64_t seed, const fs_vulkan_device* device,
                                         fs_editor** out);
FS_API void fs_editor_destroy(fs_editor* editor); /* waits for a solve in flight; NULL is fine */
FS_API const char* fs_editor_last_error(const fs_editor* editor);
FS_API const char* fs_editor_backend(const fs_editor* editor); /* "cpu", or "vulkan (DEVICE NAME)" */
/* 1 once the editor's device failed (lost, out of memory) and it went on on its CPU
 * reference: the op that met the failure returned FS_OK, solved there from the state before
 * it; the face, the undo history and the session are intact; fs_editor_backend says "cpu",
 * fs_editor_face reads the host's face and fs_editor_face_buffer fails from then on. */
FS_API int fs_editor_device_lost(const fs_editor* editor);

typedef enum fs_gesture {
  FS_GESTURE_WHOLE = 0, /* one op, solved to convergence */
  FS_GESTURE_BEGIN = 1, /* a drag or slider the user starts moving: few iterations a frame ... */
  FS_GESTURE_MOVE = 2,  /* ... warm-started from the last frame ... */
  FS_GESTURE_END = 3    /* ... and the release, solved as the logged op replays */
} fs_gesture;

typedef struct fs_report {
  int32_t solved; /* 0 for ops that need no solve (bake, mode, symmetry, undo, redo) */
  int32_t gn_iterations, pcg_iterations;
  double solve_ms;
  double energy_before, energy_after;
  uint64_t h2d_bytes, d2h_bytes; /* what the solve moved to and from the device (0 on the cpu) */
} fs_report;

/* One op in the sculpt-script JSON schema (docs/script.md), e.g.
 * {"op": "semantic", "feature": "age", "value": 10}. An op that fails changes nothing.
 * `report` may be NULL. */
FS_API fs_result fs_editor_apply(fs_editor* editor, const char* op_json, fs_gesture gesture, fs_report* report);
/* A gesture's move without blocking (Vulkan editors, once the gesture has begun): starts its
 * solve and returns; fs_editor_poll returns FS_NOT_READY while the device works and FS_OK with
 * the report once it is over (`wait` non-zero: blocks until then). One solve at a time: other
 * calls that change the editor or read its face return FS_ERROR_BUSY meanwhile. */
FS_API fs_result fs_editor_submit(fs_editor* editor, const char* op_json);
FS_API fs_result fs_editor_poll(fs_editor* editor, int wait, fs_report* report);

FS_API uint32_t fs_editor_vertex_count(const fs_editor* editor);
/* The face as shown now (on Vulkan: read back from the device), into caller-owned arrays of
 * 3 floats per vertex (millimetres, head frame); `normals` may be NULL. `vertex_capacity`: the
 * arrays' length in vertices, >= fs_editor_vertex_count. */
FS_API fs_result fs_editor_face(fs_editor* editor, float* positions, float* normals, size_t vertex_capacity);

/* The Vulkan editor's face buffer, for a renderer on the same device: #V vertices of
 * {vec4 position (w 1), vec4 normal (w 0)}, written by compute shaders on the adopted queue
 * (docs/embedding.md: the barrier before a draw reads it). */
typedef struct fs_face_buffer {
  void* buffer; /* VkBuffer */
  uint64_t size;
  uint32_t stride, position_offset, normal_offset;
} fs_face_buffer;
FS_API fs_result fs_editor_face_buffer(const fs_editor* editor, fs_face_buffer* out);

/* Every expression carried onto the face as it is now (docs/design.md#expressions), as the glTF
 * export's morph targets: `offsets` gets fs_model_expression_count x #V x 3 floats (expression,
 * then vertex, then x y z), the offsets at weight 1 in millimetres; `float_capacity` its length
 * in floats. Blending face + sum_e w_e offsets_e with w_e in 0..1 animates the sculpted face;
 * the session's face is not changed. */
FS_API fs_result fs_editor_expressions(fs_editor* editor, float* offsets, size_t float_capacity);

/* Sessions (every op so far, replayable) and exports (.glb, .gltf or .obj by the extension);
 * files are written whole or not at all. A glTF or GLB is a game asset: the semantic sliders
 * as morph targets and the character code (the session) in asset.extras.facesculpt. Opening a
 * session, or a glTF/GLB exported from the same model, replays it from the mean face; one that
 * fails to replay leaves the editor as it was. */
FS_API fs_result fs_editor_save_session(fs_editor* editor, const char* path);
FS_API fs_result fs_editor_open_session(fs_editor* editor, const char* path);
FS_API fs_result fs_editor_export(fs_editor* editor, const char* path);

/* The whole character (docs/design.md#character): MakeHuman's body with the sculpted face set in,
 * on MakeHuman's default skeleton, for an engine that builds its own mesh (fs_editor_export
 * writes the same as a GLB). 0 bones: the model carries no character (built before format 3). */
FS_API uint32_t fs_model_bone_count(const fs_model* model);
FS_API const char* fs_model_bone_name(const fs_model* model, uint32_t index); /* NULL out of range */
FS_API int32_t fs_model_bone_parent(const fs_model* model, uint32_t index);   /* -1: the root */
/* The character's counts as the editor's face makes it now (its vertex count grows with a
 * subdivided face's seam). */
FS_API fs_result fs_editor_character_size(fs_editor* editor, uint32_t* vertex_count, uint32_t* triangle_count);
/* The character now, into caller-owned arrays (any may be NULL: not written): `positions` 3
 * floats a vertex (mm, head frame; the face's fs_editor_vertex_count vertices first, as
 * fs_editor_face gives them), `triangles` 3 indices a triangle, `joints` and `weights` 4 a
 * vertex (bone indices and their weights, summing to 1), `inverse_bind` 16 floats a bone
 * (column-major, the bind pose's inverse: the bone's head at the origin). Capacities in vertices,
 * triangles and bones. */
FS_API fs_result fs_editor_character(fs_editor* editor, float* positions, uint32_t* triangles, uint16_t* joints,
                                     float* weights, float* inverse_bind, size_t vertex_capacity,
                                     size_t triangle_capacity, size_t bone_capacity);

#ifdef __cplusplus
}
#endif

#endif /* FACESCULPT_H */
