// Loads each GLB with three.js's GLTFLoader, plays its last animation with an AnimationMixer
// and writes every bone's world position at each key time (and just past the loop's end).
import fs from 'fs';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';

for (const path of process.argv.slice(2)) {
  const ours = JSON.parse(fs.readFileSync(path + '.ours.json', 'utf8'));
  const data = fs.readFileSync(path);
  const gltf = await new Promise((resolve, reject) =>
    new GLTFLoader().parse(data.buffer.slice(data.byteOffset, data.byteOffset + data.byteLength), '', resolve, reject));
  const clip = gltf.animations[gltf.animations.length - 1];
  const mixer = new THREE.AnimationMixer(gltf.scene);
  const action = mixer.clipAction(clip);
  action.setLoop(THREE.LoopRepeat, Infinity);
  action.play();
  const byName = {};
  gltf.scene.traverse((o) => { byName[o.name] = o; });
  const sanitized = (n) => THREE.PropertyBinding.sanitizeNodeName(n);
  const fps = ours.fps;
  const at = (t) => {
    mixer.setTime(t);
    gltf.scene.updateMatrixWorld(true);
    return ours.names.map((n) => {
      const o = byName[sanitized(n)] || byName[n];
      if (!o) return null;
      const v = new THREE.Vector3();
      o.getWorldPosition(v);
      return [v.x, v.y, v.z];
    });
  };
  const frames = [];
  for (let k = 0; k < ours.frames.length; k++) frames.push(at(k / fps));
  // Wrapping by time: just before the end, at the end (which is time 0 of the next play).
  const eps = 1e-4;
  const wrap = [at(clip.duration - eps), at(clip.duration + eps)];
  fs.writeFileSync(path + '.three.json', JSON.stringify({ name: clip.name, duration: clip.duration, tracks: clip.tracks.length, names: Object.keys(byName), frames, wrap }));
  console.log('checked', path, clip.name, clip.duration.toFixed(6), clip.tracks.length, 'tracks');
}
