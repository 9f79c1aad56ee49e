// The review's 3D view: the run's mesh tiles (3D Tiles tileset.json + GLB, loaded with three.js'
// GLTFLoader), the cooperative Leader's trajectory and the annotations. GLBs are y-up (x, z,
// -y of the world), so world points are converted the same way; everything is shifted by the
// coarse mesh's centre so that float precision holds over kilometres.
// Level of detail: the coarse tile (the whole network) always, and the fine tiles within
// kFineRadius of the point looked at once the camera is close (at most kMaxFineTiles at once,
// the farthest dropped); the coarse surface sits a little behind so the fine one wins. Wheel
// zoom goes to the cursor; reset() and goTo(chainage) move the camera; a scale bar follows it.
// The surface is coloured per vertex by its deviation from the pipe fitted to the map (the
// tiles' COLOR_0, the pictures' scale). A click (not a drag) on the surface or near the
// trajectory picks the chainage there (onPick).
import * as THREE from 'three';
import {GLTFLoader} from 'three/addons/loaders/GLTFLoader.js';
import {OrbitControls} from 'three/addons/controls/OrbitControls.js';
import {niceStep} from './api.js';

const kMaxFineTiles = 40;
const kFineRadius = 60.0;       // m around the point looked at
const kFineWithin = 250.0;      // m: the camera this close to that point loads fine tiles

export class Map3D {
  constructor(container, status, onPick = null) {
    this.container = container;
    this.status = status;
    this.onPick = onPick;
    this.renders = 0;
    this.frame = 0;
    this.renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
    this.renderer.setSize(container.clientWidth || 640, container.clientHeight || 420);
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x0e1016);
    this.camera = new THREE.PerspectiveCamera(55, (container.clientWidth || 640) / (container.clientHeight || 420), 0.05, 20000);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.zoomToCursor = true;
    this.controls.addEventListener('end', () => this.refine());
    this.fine = new Map();  // uri -> {scene, centre}
    this.scale = document.createElement('div');
    this.scale.className = 'scale-bar';
    container.style.position = 'relative';
    container.appendChild(this.scale);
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
    // The review's chainage: a ring across the trajectory there.
    this.here = new THREE.Mesh(new THREE.TorusGeometry(0.6, 0.06, 8, 32), new THREE.MeshBasicMaterial({color: 0xe040fb}));
    this.here.visible = false;
    this.group.add(this.here);
    const canvas = this.renderer.domElement;
    canvas.addEventListener('pointerdown', (e) => { this.down = [e.clientX, e.clientY]; });
    canvas.addEventListener('pointerup', (e) => {
      if (!this.down || Math.hypot(e.clientX - this.down[0], e.clientY - this.down[1]) > 4) return;
      const s = this.pick(e);
      if (s !== null && this.onPick) this.onPick(s);
    });
    // Drawn on demand (the camera moved, tiles came or went), not every animation frame: a 4 km
    // network's coarse level is half a million triangles, and a software GL (or a laptop's
    // battery) should not redraw it while nothing changes.
    this.controls.addEventListener('change', () => this.requestRender());
    this.requestRender();
  }

  requestRender() {
    if (this.frame) return;
    this.frame = requestAnimationFrame(() => {
      this.frame = 0;
      this.controls.update();
      this.updateScale();
      this.renderer.render(this.scene, this.camera);
      ++this.renders;
    });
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
    this.loader = loader;
    this.tileUrl = tileUrl;
    const root = tileset.root;
    const box = root.boundingVolume.box;
    this.origin = [box[0], box[1], box[2]];
    this.glbShift = new THREE.Vector3(-this.origin[0], -this.origin[2], this.origin[1]);
    const children = root.children || [];
    this.children = children.filter(c => c.content && c.boundingVolume && c.boundingVolume.box)
      .map(c => ({uri: c.content.uri, centre: this.toScene(c.boundingVolume.box.slice(0, 3))}));
    // Short networks: every fine tile at once; long ones: the coarse level, fine tiles near the camera.
    this.streaming = !(children.length > 0 && children.length <= kMaxFineTiles);
    const uris = this.streaming ? (root.content ? [root.content.uri] : []) : children.map(c => c.content.uri);
    for (const uri of uris) {
      const gltf = await loader.loadAsync(tileUrl(uri));
      gltf.scene.position.copy(this.glbShift);
      if (this.streaming) {
        // The coarse surface a little behind: where a fine tile is loaded, it shows.
        gltf.scene.traverse((o) => {
          if (o.material) { o.material.polygonOffset = true; o.material.polygonOffsetFactor = 2; o.material.polygonOffsetUnits = 4; }
        });
        // At the network's scale a 1 m bore is thinner than a pixel and its triangles draw
        // nothing: the coarse surface's vertices also as points of a fixed screen size.
        gltf.scene.updateMatrixWorld(true);
        gltf.scene.traverse((o) => {
          if (!o.isMesh || !o.geometry.attributes.position) return;
          const coloured = !!o.geometry.attributes.color;
          const dots = new THREE.Points(o.geometry, new THREE.PointsMaterial({
            color: coloured ? 0xffffff : 0x8a93a6, vertexColors: coloured, size: 2.5, sizeAttenuation: false}));
          dots.applyMatrix4(o.matrixWorld);
          this.group.add(dots);
        });
      }
      this.group.add(gltf.scene);
      ++this.loadedTiles;
      this.requestRender();
      this.setStatus(`${this.loadedTiles} of ${uris.length} tiles`);
    }
    const half = Math.max(box[3], box[7], box[11]);
    // Far enough that the network's bounding sphere fits the narrower of the view's two angles.
    const vertical = THREE.MathUtils.degToRad(this.camera.fov);
    const narrow = Math.min(vertical, 2 * Math.atan(Math.tan(vertical / 2) * this.camera.aspect));
    const radius = Math.hypot(box[3], box[7], box[11]);
    const distance = 1.05 * radius / Math.sin(narrow / 2);
    this.home = {position: new THREE.Vector3(0.45, 0.8, 0.4).normalize().multiplyScalar(distance), target: new THREE.Vector3(0, 0, 0)};
    this.camera.far = half * 20 + 100;
    this.reset();
    this.describe();
  }

  describe() {
    const fine = this.fine.size;
    this.setStatus(`${this.loadedTiles} tile(s) loaded` +
                   (this.streaming ? ` (coarse level of the whole network${fine ? `, ${fine} fine tiles near the view` : '; zoom in for the fine tiles'})` : ''));
  }

  // The camera back where it started (the whole network in view).
  reset() {
    if (!this.home) return;
    this.camera.position.copy(this.home.position);
    this.controls.target.copy(this.home.target);
    this.camera.updateProjectionMatrix();
    this.controls.update();
    this.requestRender();
    this.refine();
  }

  // The camera at the trajectory's point at chainage s (m), looking along it from behind and above.
  goTo(s) {
    if (!this.path.length) return false;
    let i = 0;
    while (i + 1 < this.path.length && this.path[i + 1].s < s) ++i;
    const here = this.toScene(this.path[i].p);
    // The direction of travel over the next few metres (the robots stand still between
    // stages: neighbouring poses are often the same point).
    let j = i;
    while (j + 1 < this.path.length && this.path[j].s - this.path[i].s < 3.0) ++j;
    if (j === i && i > 0) i = Math.max(0, i - 1);
    const ahead = this.toScene(this.path[j].p);
    const along = ahead.clone().sub(this.toScene(this.path[j === i ? i : i].p));
    if (along.lengthSq() < 1e-6) along.set(1, 0, 0);
    along.normalize();
    this.controls.target.copy(here);
    this.camera.position.copy(here.clone().addScaledVector(along, -5).add(new THREE.Vector3(0, 2.5, 0)));
    this.controls.update();
    this.here.position.copy(here);
    this.here.lookAt(here.clone().add(along));
    this.here.visible = true;
    this.requestRender();
    this.refine();
    return true;
  }

  // The chainage nearest a point in the scene: the trajectory's nearest pose.
  chainageNear(point) {
    let best = null, bestD = Infinity;
    for (const q of this.path) {
      const d = this.toScene(q.p).distanceToSquared(point);
      if (d < bestD) { bestD = d; best = q; }
    }
    return best ? best.s : null;
  }

  // The chainage under the cursor: the trajectory's point drawn within 10 px of it (the red
  // line; at the network's scale the bore is thinner than a pixel), else where the ray meets
  // the surface, taken to the trajectory's nearest pose.
  pick(e) {
    if (!this.path.length) return null;
    const rect = this.renderer.domElement.getBoundingClientRect();
    const cx = e.clientX - rect.left, cy = e.clientY - rect.top;
    let best = null, bestD = 10 * 10;
    const v = new THREE.Vector3();
    for (const q of this.path) {
      v.copy(this.toScene(q.p)).project(this.camera);
      if (v.z > 1) continue;  // behind the camera
      const d = ((v.x + 1) / 2 * rect.width - cx) ** 2 + ((1 - v.y) / 2 * rect.height - cy) ** 2;
      if (d < bestD) { bestD = d; best = q.s; }
    }
    if (best !== null) return best;
    const ray = new THREE.Raycaster();
    ray.setFromCamera(new THREE.Vector2(cx / rect.width * 2 - 1, -(cy / rect.height) * 2 + 1), this.camera);
    const meshes = [];
    this.group.traverse((o) => { if (o.isMesh && o !== this.here && !this.markers.children.includes(o)) meshes.push(o); });
    const hit = ray.intersectObjects(meshes, false)[0];
    return hit ? this.chainageNear(hit.point) : null;
  }

  // Where a chainage is on screen (CSS px in the canvas), for tests and tooltips; null off screen.
  screenOf(s) {
    if (!this.path.length) return null;
    let i = 0;
    while (i + 1 < this.path.length && this.path[i + 1].s < s) ++i;
    const v = this.toScene(this.path[i].p).project(this.camera);
    if (Math.abs(v.x) > 1 || Math.abs(v.y) > 1 || v.z > 1) return null;
    const rect = this.renderer.domElement.getBoundingClientRect();
    return [(v.x + 1) / 2 * rect.width, (1 - v.y) / 2 * rect.height];
  }

  // Fine tiles near the point looked at, once the camera is close enough; the rest dropped.
  async refine() {
    if (!this.streaming || !this.loader || !this.children) return;
    const target = this.controls.target;
    const close = this.camera.position.distanceTo(target) <= kFineWithin;
    const wanted = close ? this.children.map(c => ({c, d: c.centre.distanceTo(target)}))
      .filter(x => x.d <= kFineRadius).sort((a, b) => a.d - b.d).slice(0, kMaxFineTiles).map(x => x.c.uri) : [];
    const keep = new Set(wanted);
    for (const [uri, t] of this.fine) {
      if (keep.has(uri)) continue;
      this.group.remove(t.scene);
      t.scene.traverse((o) => { if (o.geometry) o.geometry.dispose(); if (o.material) o.material.dispose(); });
      this.fine.delete(uri);
      this.requestRender();
    }
    const generation = (this.refineGeneration = (this.refineGeneration || 0) + 1);
    for (const uri of wanted) {
      if (this.fine.has(uri)) continue;
      const gltf = await this.loader.loadAsync(this.tileUrl(uri));
      if (generation !== this.refineGeneration) return;  // the view moved on
      gltf.scene.position.copy(this.glbShift);
      this.group.add(gltf.scene);
      this.fine.set(uri, {scene: gltf.scene});
      this.requestRender();
      this.describe();
    }
    this.describe();
  }

  // A scale bar of a round length near 100 px at the distance looked at.
  updateScale() {
    const h = this.renderer.domElement.clientHeight || 420;
    const d = this.camera.position.distanceTo(this.controls.target);
    const perPx = 2 * d * Math.tan(THREE.MathUtils.degToRad(this.camera.fov / 2)) / h;
    const raw = perPx * 100;
    const nice = niceStep(raw, 0.7) || raw;
    const px = Math.round(nice / perPx);
    const text = nice >= 1000 ? `${nice / 1000} km` : nice >= 1 ? `${nice} m` : `${Math.round(nice * 100)} cm`;
    if (this.scaleText !== `${text}/${px}`) {
      this.scaleText = `${text}/${px}`;
      this.scale.innerHTML = `<span style="width:${px}px"></span>${text}`;
    }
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
    this.requestRender();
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
    this.requestRender();
  }
}
