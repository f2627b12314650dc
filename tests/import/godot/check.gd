# Loads res://model.glb as Godot's own glTF importer made it (the editor imports it first:
# tools/import-check) and prints one line "FACESCULPT_GODOT {json}": each Skeleton's bones;
# each MeshInstance's blend shapes, surfaces and skin (the Skin resource and the skeleton it is
# bound to). Exits 1 when the scene cannot be loaded or instanced.
#
#   godot3 --no-window --audio-driver Dummy --path DIR -s check.gd
extends SceneTree

var skeletons = []
var meshes = []


func walk(node, root):
	if node is Skeleton:
		var names = []
		for i in range(node.get_bone_count()):
			names.append(node.get_bone_name(i))
		skeletons.append({"path": str(root.get_path_to(node)), "bone_count": node.get_bone_count(), "bones": names})
	elif node is MeshInstance:
		var m = node.mesh
		var shapes = []
		var surfaces = 0
		if m is ArrayMesh:
			for i in range(m.get_blend_shape_count()):
				shapes.append(str(m.get_blend_shape_name(i)))
		if m != null:
			surfaces = m.get_surface_count()
		var skel = null
		if not node.skeleton.is_empty():
			var s = node.get_node_or_null(node.skeleton)
			if s != null and s is Skeleton:
				skel = str(root.get_path_to(s))
		meshes.append({"path": str(root.get_path_to(node)), "name": node.name,
				"mesh": m.resource_name if m != null else null, "surfaces": surfaces,
				"blend_shape_count": shapes.size(), "blend_shapes": shapes,
				"skin": node.skin != null, "skin_binds": node.skin.get_bind_count() if node.skin != null else 0,
				"skeleton": skel})
	for c in node.get_children():
		walk(c, root)


func _init():
	var t = OS.get_ticks_msec()
	var scene = load("res://model.glb")
	if scene == null or not (scene is PackedScene):
		printerr("FACESCULPT_GODOT_ERROR res://model.glb did not load as a scene (was it imported?)")
		OS.exit_code = 1
		quit()
		return
	var root = scene.instance()
	if root == null:
		printerr("FACESCULPT_GODOT_ERROR res://model.glb could not be instanced")
		OS.exit_code = 1
		quit()
		return
	get_root().add_child(root)  # in the tree: NodePaths (the skeleton's) resolve
	walk(root, root)
	var out = {"godot": Engine.get_version_info()["string"], "load_ms": OS.get_ticks_msec() - t,
			"skeletons": skeletons, "meshes": meshes}
	print("FACESCULPT_GODOT " + to_json(out))
	root.queue_free()
	OS.exit_code = 0
	quit()
