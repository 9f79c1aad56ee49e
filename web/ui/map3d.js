// The review's 3D view: the run's mesh tiles (3D Tiles tileset.json + GLB, loaded with three.js'
// GLTFLoader), the cooperative Leader's trajectory and the annotations. GLBs are y-up (x, z,
// -y of the world), so world points are converted the same way; everything is shifted by the
// coarse mesh's centre so that float precision holds over kilometres.
import * as THREE from 'three';
import {GLTFLoader} from 'three/addons/loaders/GLTFLoader.js';
import {OrbitControls} from 'three/addons/controls/OrbitControls.js';

const kMaxFineTiles = 40;

export class Map3D {
  constructor(container, status) {
    this.container = container;
    this.status = status;
    this.renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
    this.renderer.setSize(container.clientWidth || 640, container.clientHeight || 420);
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x0e1016);
    this.camera = new THREE.PerspectiveCamera(55, (container.clientWidth || 640) / (container.clientHeight || 420), 0.05, 20000);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x404050, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(1, 2, 1);
    this.scene.add(sun);
    this.group = new THREE.Group();
    this.scene.add(this.group);
    this.loadedTiles = 0;
    this.origin = null;
    this.path = [];
    this.markers = new THREE.Group();
    this.group.add(this.markers);
    const loop = () => {
      this.controls.update();
      this.renderer.render(this.scene, this.camera);
      this.frame = requestAnimationFrame(loop);
    };
    loop();
  }

  dispose() {
    cancelAnimationFrame(this.frame);
    this.renderer.dispose();
    this.container.innerHTML = '';
  }

  toScene(p) {
    return new THREE.Vector3(p[0] - this.origin[0], p[2] - this.origin[2], -(p[1] - this.origin[1]));
  }

  setStatus(text) { if (this.status) this.status.textContent = text; }

  async load(tileUrl, tileset) {
    const loader = new GLTFLoader();
    const root = tileset.root;
    const box = root.boundingVolume.box;
    this.origin = [box[0], box[1], box[2]];
    const glbShift = new THREE.Vector3(-this.origin[0], -this.origin[2], this.origin[1]);
    const children = root.children || [];
    const fine = children.slice(0, kMaxFineTiles);
    const uris = fine.length === children.length && fine.length > 0 ? fine.map(c => c.content.uri)
                                                                    : (root.content ? [root.content.uri] : []);
    // Short networks: every fine tile; long ones: the coarse level (the whole network).
    for (const uri of uris) {
      const gltf = await loader.loadAsync(tileUrl(uri));
      gltf.scene.position.copy(glbShift);
      this.group.add(gltf.scene);
      ++this.loadedTiles;
      this.setStatus(`${this.loadedTiles} of ${uris.length} tiles`);
    }
    const half = Math.max(box[3], box[7], box[11]);
    this.camera.position.set(half * 0.6, half * 0.8, half * 0.9);
    this.controls.target.set(0, 0, 0);
    this.camera.far = half * 20 + 100;
    this.camera.updateProjectionMatrix();
    this.setStatus(`${this.loadedTiles} tile(s) loaded` + (uris.length < children.length ? ' (coarse level of the whole network)' : ''));
  }

  setTrajectory(poses, color = 0xff6b6b) {
    if (!this.origin || poses.length < 2) return;
    const step = Math.max(1, Math.floor(poses.length / 20000));
    const points = [];
    let s = 0;
    this.path = [];
    for (let i = 0; i < poses.length; i += step) {
      if (this.path.length) {
        const q = this.path[this.path.length - 1].p;
        s += Math.hypot(poses[i].p[0] - q[0], poses[i].p[1] - q[1], poses[i].p[2] - q[2]);
      }
      this.path.push({s, p: poses[i].p});
      points.push(this.toScene(poses[i].p));
    }
    const geometry = new THREE.BufferGeometry().setFromPoints(points);
    this.group.add(new THREE.Line(geometry, new THREE.LineBasicMaterial({color})));
  }

  // Annotations sit on the trajectory at their chainage (distance along it).
  setAnnotations(list) {
    this.markers.clear();
    if (!this.path.length) return;
    for (const a of list) {
      let best = this.path[0];
      for (const q of this.path) if (Math.abs(q.s - a.chainage_m) < Math.abs(best.s - a.chainage_m)) best = q;
      const marker = new THREE.Mesh(new THREE.SphereGeometry(0.25, 12, 8), new THREE.MeshBasicMaterial({color: 0xe9a23b}));
      marker.position.copy(this.toScene(best.p));
      this.markers.add(marker);
    }
  }
}
