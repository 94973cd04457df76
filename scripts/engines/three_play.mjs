// Plays a GLB's animation N times in a row with three.js's AnimationMixer (LoopRepeat, advanced
// one frame at a time as a render loop would) and prints per-frame world positions of chosen
// nodes as CSV on stdout, between BEGIN CSV and END CSV lines.
//
//   node three_play.mjs FILE.glb --loops 3 --fps 120 --bones Hips,LeftFoot [--animation NAME]
//        [--root-motion BONE]
//
// With --root-motion BONE the bone's tracks are taken off the clip (the bone keeps its first
// pose) and its per-frame motion (the change of its local transform from one frame to the next,
// across the wrap as last-key-to-end plus start-to-now) is accumulated on the scene root, as a
// game applies root motion, so the bone's world transform is the accumulated motion times its
// first pose; columns motion_x/y/z give the accumulated origin. three.js has no root motion of
// its own: this is the usual game-side use of a root track.
import fs from 'fs';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';

const argv = process.argv.slice(2);
const file = argv[0];
const opt = (name, def) => {
  const i = argv.indexOf(name);
  return i >= 0 ? argv[i + 1] : def;
};
const loops = parseInt(opt('--loops', '3'));
const fps = parseFloat(opt('--fps', '30'));
const bones = opt('--bones', 'Hips').split(',');
const rootMotion = opt('--root-motion', null);

const data = fs.readFileSync(file);
const gltf = await new Promise((resolve, reject) =>
  new GLTFLoader().parse(data.buffer.slice(data.byteOffset, data.byteOffset + data.byteLength), '', resolve, reject));
const wanted = opt('--animation', null);
const clip = wanted ? gltf.animations.find((a) => a.name === wanted) : gltf.animations[gltf.animations.length - 1];
if (!clip) {
  console.error(`three_play: no animation ${wanted} in ${file}: ${gltf.animations.map((a) => a.name)}`);
  process.exit(1);
}
const byName = {};
gltf.scene.traverse((o) => { byName[o.name] = o; });
const find = (n) => byName[THREE.PropertyBinding.sanitizeNodeName(n)] || byName[n];
for (const b of bones.concat(rootMotion ? [rootMotion] : [])) {
  if (!find(b)) {
    console.error(`three_play: no node ${b} in ${file}`);
    process.exit(1);
  }
}

let played = clip;
let sampler = null;
let m0 = null;
if (rootMotion) {
  const rm = THREE.PropertyBinding.sanitizeNodeName(rootMotion);
  played = clip.clone();
  played.tracks = played.tracks.filter((t) => THREE.PropertyBinding.parseTrackName(t.name).nodeName !== rm);
  // The root bone's own local transform at any time, from the original tracks.
  const tracks = clip.tracks.filter((t) => THREE.PropertyBinding.parseTrackName(t.name).nodeName === rm);
  const node = find(rootMotion);
  const first = { p: node.position.clone(), q: node.quaternion.clone(), s: node.scale.clone() };
  const interp = tracks.map((t) => ({ prop: THREE.PropertyBinding.parseTrackName(t.name).propertyName, i: t.createInterpolant() }));
  sampler = (t) => {
    const p = first.p.clone(), q = first.q.clone(), s = first.s.clone();
    for (const { prop, i } of interp) {
      const v = i.evaluate(t);
      if (prop === 'position') p.fromArray(v);
      if (prop === 'quaternion') q.fromArray(v);
      if (prop === 'scale') s.fromArray(v);
    }
    return new THREE.Matrix4().compose(p, q, s);
  };
  m0 = sampler(0);
  m0.decompose(node.position, node.quaternion, node.scale);
}

const mixer = new THREE.AnimationMixer(gltf.scene);
const action = mixer.clipAction(played);
action.setLoop(THREE.LoopRepeat, Infinity);
action.play();
const holder = new THREE.Group();
holder.add(gltf.scene);
const motion = new THREE.Matrix4();
const dt = 1 / fps;
const steps = Math.round(clip.duration * fps) * loops;
console.log(`INFO animation=${clip.name} length=${clip.duration.toFixed(6)} tracks=${clip.tracks.length} loops=${loops} fps=${fps} animations=${gltf.animations.map((a) => a.name)}`);
console.log('BEGIN CSV');
console.log(['step', 'time'].concat(bones.flatMap((b) => [`${b}_x`, `${b}_y`, `${b}_z`]), rootMotion ? ['motion_x', 'motion_y', 'motion_z'] : []).join(','));
let local = 0;
mixer.setTime(0);
for (let k = 0; k <= steps; k++) {
  if (k > 0) {
    mixer.update(dt);
    if (sampler) {
      const L = clip.duration;
      let next = local + dt;
      let delta;
      if (next > L + 1e-9) {
        next -= L;
        delta = sampler(local).invert().multiply(sampler(L)).multiply(sampler(0).invert().multiply(sampler(next)));
      } else {
        delta = sampler(local).invert().multiply(sampler(next));
      }
      local = next;
      // On the scene root, with the bone held at its first pose M0: M0 delta M0^-1, so the
      // bone's world transform is the accumulated ground motion times its own track's.
      motion.multiply(m0.clone().multiply(delta).multiply(m0.clone().invert()));
      holder.matrix.copy(motion);
      holder.matrixAutoUpdate = false;
    }
  }
  holder.updateMatrixWorld(true);
  const row = [k, (k * dt).toFixed(6)];
  for (const b of bones) {
    const v = new THREE.Vector3();
    find(b).getWorldPosition(v);
    row.push(v.x.toFixed(6), v.y.toFixed(6), v.z.toFixed(6));
  }
  if (rootMotion) {
    const o = new THREE.Vector3().setFromMatrixPosition(motion);
    row.push(o.x.toFixed(6), o.y.toFixed(6), o.z.toFixed(6));
  }
  console.log(row.join(','));
}
console.log('END CSV');
