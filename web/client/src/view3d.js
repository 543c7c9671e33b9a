// The design in 3-D: the stones at their poses (proposals as ghosts), the
// support polygons, soft shadows on the ground, orbit controls (mouse and
// touch). Cairn's world is Z-up; three.js is Y-up: everything lives in a
// group turned by −90° about X. Stone meshes come from the server as GLB
// (one named node each, its own frame).
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';

const loader = new GLTFLoader();

function poseToMatrix(pose) {
  // The plan document's pose: position [x,y,z], quaternion [w,x,y,z].
  const [w, x, y, z] = pose.quaternion;
  const matrix = new THREE.Matrix4();
  matrix.compose(new THREE.Vector3(...pose.position), new THREE.Quaternion(x, y, z, w),
                 new THREE.Vector3(1, 1, 1));
  return matrix;
}

export class DesignView {
  constructor(canvas, { onPick } = {}) {
    this.canvas = canvas;
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio);
    this.renderer.shadowMap.enabled = true;
    this.renderer.shadowMap.type = THREE.PCFSoftShadowMap;
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xd9dde2);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.01, 50);
    this.camera.position.set(0.8, 0.55, 0.8);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.target.set(0, 0.12, 0);
    this.controls.enableDamping = true;
    this.world = new THREE.Group();
    this.world.rotation.x = -Math.PI / 2;  // Z-up → Y-up
    this.scene.add(this.world);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8d8570, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 2.2);
    sun.position.set(1.2, 2.0, 0.8);
    sun.castShadow = true;
    sun.shadow.mapSize.set(2048, 2048);
    Object.assign(sun.shadow.camera, { left: -0.6, right: 0.6, top: 0.6, bottom: -0.6, near: 0.1, far: 5 });
    this.scene.add(sun);
    const ground = new THREE.Mesh(new THREE.PlaneGeometry(4, 4),
                                  new THREE.MeshStandardMaterial({ color: 0xc8c4ba, roughness: 1 }));
    ground.receiveShadow = true;
    this.world.add(ground);
    const grid = new THREE.GridHelper(2, 20, 0x9a968c, 0xb2ada3);
    grid.rotation.x = Math.PI / 2;  // in the world's XY plane
    grid.position.z = 0.0005;
    this.world.add(grid);
    this.geometries = new Map();  // stone id → Promise<BufferGeometry>
    this.stones = [];             // one mesh per placement
    this.supports = new THREE.Group();
    this.world.add(this.supports);
    this.selected = -1;
    this.raycaster = new THREE.Raycaster();
    canvas.addEventListener('pointerup', (event) => this.pick(event, onPick));
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
    this.renderer.setAnimationLoop(() => {
      this.controls.update();
      this.renderer.render(this.scene, this.camera);
    });
  }

  resize() {
    const { clientWidth: w, clientHeight: h } = this.canvas;
    if (w === 0 || h === 0) return;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  geometry(stoneId) {
    if (!this.geometries.has(stoneId)) {
      this.geometries.set(stoneId, loader.loadAsync(`/api/stones/${encodeURIComponent(stoneId)}/mesh.glb`)
        .then((gltf) => {
          let geometry = null;
          gltf.scene.traverse((node) => { if (node.isMesh && !geometry) geometry = node.geometry; });
          return geometry;
        }));
    }
    return this.geometries.get(stoneId);
  }

  /** Shows the plan's placements (and each one's support polygon). */
  async setPlacements(placements, colors) {
    const token = (this.version = (this.version ?? 0) + 1);
    const meshes = await Promise.all(placements.map(async (p) => {
      const geometry = await this.geometry(p.stone_id);
      const ghost = p.status === 'proposed';
      const mesh = new THREE.Mesh(geometry, this.material(p.stone_id, ghost, colors));
      mesh.matrixAutoUpdate = false;
      mesh.matrix.copy(poseToMatrix(p.settled_pose ?? p.pose));
      mesh.castShadow = !ghost;
      mesh.receiveShadow = true;
      mesh.userData = { index: p.index, ghost };
      return mesh;
    }));
    if (token !== this.version) return;  // a newer plan arrived meanwhile
    for (const mesh of this.stones) this.world.remove(mesh);
    this.stones = meshes;
    for (const mesh of meshes) this.world.add(mesh);
    this.supports.clear();
    for (const p of placements) {
      const points = (p.support?.points ?? []).map((q) => new THREE.Vector3(q[0], q[1], q[2] + 0.001));
      if (points.length < 3) continue;
      const line = new THREE.LineLoop(new THREE.BufferGeometry().setFromPoints(points),
                                      new THREE.LineBasicMaterial({ color: 0x1a73e8 }));
      this.supports.add(line);
    }
    this.highlight(this.selected);
  }

  /**
   * The cell as the robot built it: the executed stack at its measured
   * poses, and the next placement's target as a ghost (the operator's
   * preview). Replaces the design's stones until showDesign().
   */
  async showExecution(execution, colors) {
    const token = (this.version = (this.version ?? 0) + 1);
    const wanted = (execution.stack ?? []).map((i) => ({ ...execution.cell[i], ghost: false }));
    if (execution.pending) {
      wanted.push({ stone_id: execution.pending.stone_id, pose: execution.pending.target, ghost: true });
    }
    const meshes = await Promise.all(wanted.map(async (item) => {
      const mesh = new THREE.Mesh(await this.geometry(item.stone_id), this.material(item.stone_id, item.ghost, colors));
      mesh.matrixAutoUpdate = false;
      mesh.matrix.copy(poseToMatrix(item.pose));
      mesh.castShadow = !item.ghost;
      mesh.userData = { index: -1, ghost: item.ghost };
      return mesh;
    }));
    if (token !== this.version) return;
    for (const mesh of this.stones) this.world.remove(mesh);
    this.stones = meshes;
    for (const mesh of meshes) this.world.add(mesh);
    this.supports.clear();
  }

  material(stoneId, ghost, colors) {
    const color = new THREE.Color().setRGB(...(colors.get(stoneId) ?? [0.62, 0.58, 0.52]),
                                           THREE.LinearSRGBColorSpace);
    return new THREE.MeshStandardMaterial({ color, roughness: 0.9, transparent: ghost,
                                            opacity: ghost ? 0.45 : 1, depthWrite: !ghost });
  }

  /** Moves the stones to the simulation's poses (a "frame" message). */
  setPoses(poses) {
    poses.forEach((pose, i) => { if (this.stones[i]) this.stones[i].matrix.copy(poseToMatrix(pose)); });
  }

  highlight(index) {
    this.selected = index;
    for (const mesh of this.stones) {
      mesh.material.emissive?.setHex(mesh.userData.index === index ? 0x2a4a6a : 0x000000);
    }
  }

  pick(event, onPick) {
    if (!onPick) return;
    const rect = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((event.clientX - rect.left) / rect.width) * 2 - 1,
                                  -((event.clientY - rect.top) / rect.height) * 2 + 1);
    this.raycaster.setFromCamera(ndc, this.camera);
    const hit = this.raycaster.intersectObjects(this.stones, false)[0];
    if (hit) onPick(hit.object.userData.index);
  }

  ghostCount() {
    return this.stones.filter((mesh) => mesh.userData.ghost).length;
  }
  stoneCount() {
    return this.stones.length;
  }
}
