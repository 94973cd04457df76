# Plays an imported glTF's animation N times in a row with Godot 3's AnimationPlayer (looping on,
# advanced one frame at a time as a game's process loop would) and prints per-frame world
# positions of chosen bones as CSV on stdout, between BEGIN CSV and END CSV lines.
#
#   godot3-server --path PROJECT -s play.gd scene=res://input/FILE.glb loops=3 fps=120 \
#       bones=Hips,LeftFoot [animation=NAME] [root_motion=BONE]
#
# With root_motion=BONE an AnimationTree plays the animation instead, with that bone's track as
# its root motion track (Godot then leaves the bone at its rest pose), and the per-frame root
# motion it reports is accumulated on the character; the printed positions are the character's
# (the accumulated transform times the bones' poses), plus the accumulated origin (columns
# motion_x/y/z). Godot 3 reports the root track's change of rotation relative to the previous
# frame but its change of translation in the track's parent space, so the translation is turned
# by the character's heading relative to the track's own heading at the previous frame (read
# from the animation); applying both as one transform (`orientation *= root_motion`) turns the
# travel twice on a loop that turns. rm_naive=1 applies it that way instead.
extends SceneTree

func arg_map():
	var m = {}
	for a in OS.get_cmdline_args():
		var i = a.find("=")
		if i > 0:
			m[a.substr(0, i)] = a.substr(i + 1, a.length() - i - 1)
	return m

func find_kind(node, kind):
	if node.is_class(kind):
		return node
	for c in node.get_children():
		var f = find_kind(c, kind)
		if f != null:
			return f
	return null

# Godot 3's glTF importer renames bones (LeftHip becomes left_hip): bones are matched on their
# names lower-cased with everything but letters and digits dropped.
func plain(name):
	var out = ""
	for c in name.to_lower():
		if (c >= "a" and c <= "z") or (c >= "0" and c <= "9"):
			out += c
	return out

func find_bone(skel, name):
	for j in range(skel.get_bone_count()):
		if plain(skel.get_bone_name(j)) == plain(name):
			return j
	return -1

func fail(msg):
	printerr("play.gd: " + msg)
	quit(1)

func _init():
	var a = arg_map()
	if not a.has("scene"):
		fail("scene=res://... is required")
		return
	var packed = load(a["scene"])
	if packed == null:
		fail("cannot load " + a["scene"] + " (was it imported? run godot3-server --path PROJECT -e --quit first)")
		return
	var inst = packed.instance()
	get_root().add_child(inst)
	var player = find_kind(inst, "AnimationPlayer")
	var skel = find_kind(inst, "Skeleton")
	if player == null or skel == null:
		fail("no AnimationPlayer or Skeleton in " + a["scene"])
		return
	var names = player.get_animation_list()
	var anim_name = a.get("animation", names[names.size() - 1])
	if not player.has_animation(anim_name):
		fail("no animation " + anim_name + " in " + str(names))
		return
	var anim = player.get_animation(anim_name)
	anim.loop = true
	var loops = int(a.get("loops", "3"))
	var fps = float(a.get("fps", "30"))
	var bones = a.get("bones", "Hips").split(",")
	var idx = []
	for b in bones:
		var i = find_bone(skel, b)
		if i < 0:
			var have = []
			for j in range(skel.get_bone_count()):
				have.append(skel.get_bone_name(j))
			fail("no bone " + b + "; the skeleton's bones: " + str(have))
			return
		idx.append(i)
	var steps = int(round(anim.length * fps)) * loops
	var dt = 1.0 / fps
	var tree = null
	var motion = Transform()
	var rm_track = -1
	var naive = a.get("rm_naive", "0") == "1"
	if a.has("root_motion"):
		tree = AnimationTree.new()
		inst.add_child(tree)
		var node = AnimationNodeAnimation.new()
		node.animation = anim_name
		tree.tree_root = node
		tree.anim_player = tree.get_path_to(player)
		var rb = find_bone(skel, a["root_motion"])
		if rb < 0:
			fail("no bone " + a["root_motion"] + " for root motion")
			return
		var track_path = NodePath(str(player.get_node(player.root_node).get_path_to(skel)) + ":" + skel.get_bone_name(rb))
		tree.root_motion_track = NodePath(str(inst.get_path_to(skel)) + ":" + skel.get_bone_name(rb))
		rm_track = anim.find_track(track_path)
		if rm_track < 0:
			fail("no transform track " + str(track_path) + " in " + anim_name)
			return
		var first = anim.transform_track_interpolate(rm_track, 0.0)
		motion = Transform(Basis(first[1]), first[0])
		tree.process_mode = AnimationTree.ANIMATION_PROCESS_MANUAL
		tree.active = true
		tree.advance(0.0)  # pose the first frame; its root motion is none
	else:
		player.play(anim_name)
		player.playback_process_mode = AnimationPlayer.ANIMATION_PROCESS_MANUAL
		player.seek(0.0, true)
	print("INFO animation=%s length=%.6f tracks=%d loops=%d fps=%s animations=%s" % [anim_name, anim.length, anim.get_track_count(), loops, str(fps), str(names)])
	print("BEGIN CSV")
	var header = "step,time"
	for b in bones:
		header += ",%s_x,%s_y,%s_z" % [b, b, b]
	if tree != null:
		header += ",motion_x,motion_y,motion_z"
	print(header)
	for k in range(steps + 1):
		if k > 0:
			if tree != null:
				tree.advance(dt)
				var rm = tree.get_root_motion_transform()
				if naive:
					motion = motion * rm
				else:
					var prev = anim.transform_track_interpolate(rm_track, fmod((k - 1) * dt, anim.length))
					motion.origin += (motion.basis * Basis(prev[1]).inverse()).xform(rm.origin)
					motion.basis = motion.basis * rm.basis
			else:
				player.advance(dt)
		var row = "%d,%.6f" % [k, k * dt]
		for i in idx:
			var p = motion * (skel.global_transform * skel.get_bone_global_pose(i)).origin
			row += ",%.6f,%.6f,%.6f" % [p.x, p.y, p.z]
		if tree != null:
			row += ",%.6f,%.6f,%.6f" % [motion.origin.x, motion.origin.y, motion.origin.z]
		print(row)
	print("END CSV")
	quit(0)
