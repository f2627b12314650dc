# Imports a GLB with Blender's own glTF importer (run headless by sculpt_cli_test) and prints
# what an artist would get, as one line "FACESCULPT {json}": per mesh object its vertex count,
# shape keys (and how far each moves the mesh), UV layers and vertex groups; per armature its
# bones.
#
#   blender -b --factory-startup --python-exit-code 1 --python blender_import.py -- FILE.glb
import json
import sys

import bpy
import numpy

# Debian's Blender 3.4 importer still uses numpy.bool, which Debian's numpy has removed.
if not hasattr(numpy, "bool"):
    numpy.bool = bool

path = sys.argv[sys.argv.index("--") + 1]
for o in list(bpy.data.objects):
    bpy.data.objects.remove(o)
bpy.ops.import_scene.gltf(filepath=path)

out = {"meshes": {}, "armatures": {}}
for o in bpy.data.objects:
    if o.type == "MESH":
        keys = o.data.shape_keys.key_blocks if o.data.shape_keys else []
        moves = {}
        for k in keys[1:]:
            d = [(a.co - b.co).length for a, b in zip(k.data, keys[0].data)]
            moves[k.name] = max(d) if d else 0.0
        out["meshes"][o.name] = {"vertices": len(o.data.vertices), "shape_keys": [k.name for k in keys],
                                 "shape_key_max_move": moves, "uv_layers": len(o.data.uv_layers),
                                 "vertex_groups": sorted(g.name for g in o.vertex_groups)}
    elif o.type == "ARMATURE":
        out["armatures"][o.name] = sorted(b.name for b in o.data.bones)
print("FACESCULPT " + json.dumps(out))
