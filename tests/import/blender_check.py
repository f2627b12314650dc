# Imports a GLB with Blender's own glTF importer, headless, and writes what an artist gets as
# JSON: per armature its bones; per mesh object its vertex count, shape keys, UV layers, vertex
# groups and image-textured materials; and the measured effect of posing the imported rig
# (upperarm01.L turned 45 degrees: how far the hand's vertices move) and of the jawOpen shape
# key, both through the evaluated mesh (depsgraph), so the armature modifier and the weights
# the importer made are what is measured. Optionally one small Cycles frame of the character.
# Distances are in the GLB's own units (Blender's importer does not scale): the caller converts.
# Parts the GLB lacks (no upperarm01.L, no jawOpen) are reported as null, not as an error.
#
#   blender -b --factory-startup --python-exit-code 1 --python tests/import/blender_check.py \
#     -- FILE.glb OUT.json [RENDER.png]
#
# Exits non-zero on any exception (and when the importer does not finish).
import json
import math
import os
import sys
import time
import traceback

import bpy
import numpy
from mathutils import Vector

# Debian's Blender 3.4 glTF importer (io_import_scene_gltf2) still uses numpy.bool, an alias
# that NumPy 1.24 (Debian bookworm's) removed; without it the import of any skinned mesh fails
# with "AttributeError: module 'numpy' has no attribute 'bool'".
if not hasattr(numpy, "bool"):
    numpy.bool = bool

ARM_BONE = "upperarm01.L"
HAND_GROUPS = ("hand.L", "wrist.L")
JAW_KEY = "jawOpen"


def world_coords(obj, depsgraph):
    """The evaluated (modifiers, shape keys, pose) vertex positions of obj, world space, (n, 3)."""
    ev = obj.evaluated_get(depsgraph)
    me = ev.to_mesh()
    co = numpy.empty(len(me.vertices) * 3, dtype=numpy.float64)
    me.vertices.foreach_get("co", co)
    ev.to_mesh_clear()
    co = co.reshape(-1, 3)
    m = numpy.array(ev.matrix_world, dtype=numpy.float64)
    return co @ m[:3, :3].T + m[:3, 3]


def image_materials(obj):
    out = []
    for slot in obj.material_slots:
        mat = slot.material
        if mat is None or not mat.use_nodes or mat.node_tree is None:
            continue
        images = [{"name": n.image.name, "size": list(n.image.size)} for n in mat.node_tree.nodes
                  if n.type == "TEX_IMAGE" and n.image is not None]
        if images:
            out.append({"material": mat.name, "images": images})
    return out


def dominant_groups(obj):
    """Per vertex the name of the vertex group weighting it most (None if unweighted)."""
    names = {g.index: g.name for g in obj.vertex_groups}
    out = []
    for v in obj.data.vertices:
        best = max(v.groups, key=lambda g: g.weight, default=None)
        out.append(names.get(best.group) if best is not None and best.weight > 0 else None)
    return out


def measure_pose(meshes, armatures, depsgraph, view_layer):
    """Turns ARM_BONE 45 degrees about its local Z (across the bone, a swing of the arm) and
    reports how far the vertices most weighted to the hand/wrist move. None without the bone."""
    rig = next((a for a in armatures if ARM_BONE in a.pose.bones), None)
    if rig is None:
        return None
    # The meshes this rig deforms, and their vertices that belong to the hand.
    hands = []
    for o in meshes:
        if not any(m.type == "ARMATURE" and m.object == rig for m in o.modifiers):
            continue
        groups = dominant_groups(o)
        idx = [i for i, g in enumerate(groups) if g in HAND_GROUPS]
        hands.append((o, numpy.array(idx, dtype=numpy.int64)))
    before = {o.name: world_coords(o, depsgraph) for o, _ in hands}
    pb = rig.pose.bones[ARM_BONE]
    saved = (pb.rotation_mode, tuple(pb.rotation_euler), tuple(pb.rotation_quaternion))
    pb.rotation_mode = "XYZ"
    pb.rotation_euler = (0.0, 0.0, math.radians(45.0))
    view_layer.update()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    result = {"bone": ARM_BONE, "rig": rig.name, "degrees": 45.0, "axis": "bone local Z", "meshes": {}}
    hand_max = None
    for o, idx in hands:
        d = numpy.linalg.norm(world_coords(o, depsgraph) - before[o.name], axis=1)
        r = {"hand_vertices": int(idx.size), "max_move_any_vertex": float(d.max()) if d.size else 0.0,
             "hand_max_move": float(d[idx].max()) if idx.size else None,
             "hand_mean_move": float(d[idx].mean()) if idx.size else None}
        result["meshes"][o.name] = r
        if r["hand_max_move"] is not None:
            hand_max = max(hand_max or 0.0, r["hand_max_move"])
    result["hand_max_move"] = hand_max
    pb.rotation_mode = saved[0]
    pb.rotation_euler = saved[1]
    pb.rotation_quaternion = saved[2]
    view_layer.update()
    return result


def measure_key(meshes, depsgraph, view_layer):
    """Sets JAW_KEY to 1 on each mesh that has it and reports how far its vertices move: the
    largest move, and the move of the lowest vertex (the chin on a head). None without the key."""
    out = {}
    for o in meshes:
        keys = o.data.shape_keys
        if keys is None or JAW_KEY not in keys.key_blocks:
            continue
        kb = keys.key_blocks[JAW_KEY]
        before = world_coords(o, depsgraph)
        saved = kb.value
        kb.value = 1.0
        view_layer.update()
        after = world_coords(o, bpy.context.evaluated_depsgraph_get())
        kb.value = saved
        view_layer.update()
        d = numpy.linalg.norm(after - before, axis=1)
        low = int(numpy.argmin(before[:, 2]))  # Blender's Z is the GLB's +y (up)
        out[o.name] = {"max_move": float(d.max()), "moved_vertices": int((d > 1e-6).sum()),
                       "lowest_vertex": low, "lowest_vertex_move": float(d[low])}
    if not out:
        return None
    return {"key": JAW_KEY, "meshes": out, "max_move": max(m["max_move"] for m in out.values())}


def render(path, meshes, depsgraph):
    scene = bpy.context.scene
    pts = numpy.concatenate([world_coords(o, depsgraph) for o in meshes if len(o.data.vertices)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, size = (lo + hi) / 2, hi - lo
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 12
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    scene.render.resolution_x, scene.render.resolution_y = 480, 640
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = path
    # The camera in front (the GLB's +z forward is Blender's -Y), looking along +Y; the 50 mm
    # lens on a 36 mm sensor fits the taller (vertical) side: distance for both sides, 12% margin.
    cam_data = bpy.data.cameras.new("check_camera")
    cam_data.lens, cam_data.sensor_width, cam_data.sensor_fit = 50.0, 36.0, "AUTO"
    vfov = 2 * math.atan(18.0 / 50.0)
    hfov = 2 * math.atan(18.0 * 480 / 640 / 50.0)
    dist = 1.12 * max(size[2] / 2 / math.tan(vfov / 2), size[0] / 2 / math.tan(hfov / 2)) + size[1] / 2
    cam_data.clip_start, cam_data.clip_end = dist * 0.01, dist * 10
    cam = bpy.data.objects.new("check_camera", cam_data)
    scene.collection.objects.link(cam)
    cam.location = Vector((centre[0], centre[1] - dist, centre[2]))
    cam.rotation_euler = (math.radians(90.0), 0.0, 0.0)
    scene.camera = cam
    # A sun from the front, above and to the left, and a grey sky for fill.
    sun_data = bpy.data.lights.new("check_sun", "SUN")
    sun_data.energy = 4.0
    sun = bpy.data.objects.new("check_sun", sun_data)
    scene.collection.objects.link(sun)
    sun.rotation_euler = (math.radians(55.0), 0.0, math.radians(-30.0))
    if scene.world is None:
        scene.world = bpy.data.worlds.new("check_world")
    scene.world.use_nodes = True
    bg = scene.world.node_tree.nodes.get("Background")
    if bg is not None:
        bg.inputs[0].default_value = (0.35, 0.38, 0.42, 1.0)
        bg.inputs[1].default_value = 1.0
    t = time.time()
    bpy.ops.render.render(write_still=True)
    if not os.path.isfile(path):
        raise RuntimeError("Cycles wrote no image to " + path)
    return {"path": path, "seconds": round(time.time() - t, 2), "samples": scene.cycles.samples,
            "resolution": [480, 640], "camera_distance": dist, "bbox_min": lo.tolist(), "bbox_max": hi.tolist()}


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) not in (2, 3):
        raise SystemExit("usage: blender -b --python blender_check.py -- FILE.glb OUT.json [RENDER.png]")
    glb, out_path = argv[0], argv[1]
    png = os.path.abspath(argv[2]) if len(argv) == 3 else None
    for o in list(bpy.data.objects):  # the factory scene's cube, camera and light
        bpy.data.objects.remove(o)
    t = time.time()
    status = bpy.ops.import_scene.gltf(filepath=glb)
    if status != {"FINISHED"}:
        raise RuntimeError("glTF import of %s returned %s" % (glb, status))
    out = {"file": glb, "blender": bpy.app.version_string, "import_seconds": round(time.time() - t, 2),
           "armatures": {}, "meshes": {}}
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    armatures = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    for a in armatures:
        names = [b.name for b in a.data.bones]
        out["armatures"][a.name] = {"bone_count": len(names), "bones": names}
    for o in meshes:
        keys = o.data.shape_keys.key_blocks if o.data.shape_keys else []
        rigs = [m.object.name for m in o.modifiers if m.type == "ARMATURE" and m.object is not None]
        out["meshes"][o.name] = {
            "mesh": o.data.name, "vertices": len(o.data.vertices), "polygons": len(o.data.polygons),
            "shape_keys": [k.name for k in keys[1:]],  # without the basis
            "basis": keys[0].name if len(keys) else None,
            "uv_layers": len(o.data.uv_layers), "vertex_groups": len(o.vertex_groups),
            "armature": rigs[0] if rigs else None, "image_materials": image_materials(o)}
    view_layer = bpy.context.view_layer
    view_layer.update()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    out["pose"] = measure_pose(meshes, armatures, depsgraph, view_layer)
    out["jaw_open"] = measure_key(meshes, bpy.context.evaluated_depsgraph_get(), view_layer)
    out["render"] = None
    if png:
        out["render"] = render(png, meshes, bpy.context.evaluated_depsgraph_get())
    tmp = out_path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(out, f, indent=1)
    os.replace(tmp, out_path)
    print("FACESCULPT_BLENDER wrote %s: %d armature(s), %d mesh object(s)" % (out_path, len(armatures), len(meshes)))


try:
    main()
except BaseException:  # SystemExit from usage included: any failure is a non-zero exit
    traceback.print_exc()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(1)
sys.stdout.flush()
