// The 3D view: three.js scene, orbit camera, glTF (Draco) loading, display modes, before/after
// comparison and animation playback. No knowledge of jobs or the API: the App hands it files.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';

const SURFACE_COLOR = 0xc9ced8;
const LINE_COLOR = 0xffb347;
const WIRE_COLOR = 0x20242c;

function disposeObject(root) {
  root.traverse((o) => {
    if (o.geometry) o.geometry.dispose();
    const mats = Array.isArray(o.material) ? o.material : o.material ? [o.material] : [];
    for (const m of mats) m.dispose();
  });
}

function isOverlay(o) {
  for (let p = o; p; p = p.parent) if (p.userData && p.userData.facet && p.userData.facet.overlay) return true;
  return false;
}

export class Viewer {
  /** @param {HTMLElement} container the element the canvas fills (focusable for keys) */
  constructor(container, { dracoPath = 'node_modules/three/examples/jsm/libs/draco/gltf/' } = {}) {
    this.container = container;
    this.renderer = new THREE.WebGLRenderer({ antialias: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    this.renderer.setClearColor(0x1d2027);
    this.renderer.domElement.setAttribute('aria-label', '3D view of the current mesh; arrow keys pan, plus and minus zoom');
    this.renderer.domElement.setAttribute('role', 'img');
    container.appendChild(this.renderer.domElement);

    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.01, 1000);
    this.camera.position.set(2, 1.5, 3);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x3a3f4a, 1.6));
    const key = new THREE.DirectionalLight(0xffffff, 1.8);
    key.position.set(1, 1.4, 1.2);
    this.camera.add(key);
    this.scene.add(this.camera);

    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.listenToKeyEvents(container);
    this.controls.addEventListener('change', () => this.requestRender());

    this.draco = new DRACOLoader().setDecoderPath(dracoPath);
    this.loader = new GLTFLoader().setDRACOLoader(this.draco);

    this.result = new THREE.Group();   // the job's result (or the mesh being looked at)
    this.before = new THREE.Group();   // the job's input, for comparison
    this.scene.add(this.result, this.before);

    this.display = { wireframe: false, flat: false, vertexColors: true, overlays: true, compare: 'off', showing: 'after' };
    this.mixer = null;
    this.clip = null;
    this.playing = false;
    this.lastTick = 0;
    this.listeners = new Set();

    this.resizeObserver = new ResizeObserver(() => this.resize());
    this.resizeObserver.observe(container);
    this.resize();
  }

  /** Called with 'time' while an animation plays, and 'content' when the content changes. */
  onChange(fn) { this.listeners.add(fn); return () => this.listeners.delete(fn); }
  emit(what) { for (const fn of this.listeners) fn(what); }

  /** Parses a glTF/GLB (bytes) into a loaded glTF object; Draco is decoded by the local decoder. */
  async parse(bytes) {
    const buf = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
    return this.loader.parseAsync(buf, '');
  }

  /** Loads bytes as the result, and optionally `beforeBytes` as the input to compare with. */
  async load(bytes, beforeBytes = null) {
    const [after, before] = await Promise.all([this.parse(bytes), beforeBytes ? this.parse(beforeBytes) : null]);
    this.setContent(after, before);
    return after;
  }

  /** Shows a loaded glTF (and its input for comparison), framed. */
  setContent(gltf, beforeGltf = null) {
    this.clear();
    this.gltf = gltf;
    this.result.add(gltf.scene);
    if (beforeGltf) this.before.add(beforeGltf.scene);
    this.prepare(this.result);
    this.prepare(this.before);
    if (gltf.animations && gltf.animations.length) {
      this.mixer = new THREE.AnimationMixer(gltf.scene);
      this.clip = gltf.animations[0];
      this.action = this.mixer.clipAction(this.clip);
      this.action.play();
      this.mixer.setTime(0);
      this.playing = false;
    }
    this.applyDisplay();
    this.frame();
    this.emit('content');
  }

  clear() {
    for (const g of [this.result, this.before]) {
      for (const child of [...g.children]) {
        g.remove(child);
        disposeObject(child);
      }
    }
    this.mixer = null;
    this.clip = null;
    this.action = null;
    this.playing = false;
    this.gltf = null;
    this.requestRender();
    this.emit('content');
  }

  dispose() {
    this.clear();
    this.resizeObserver.disconnect();
    this.controls.dispose();
    this.draco.dispose();
    this.renderer.dispose();
    this.renderer.domElement.remove();
  }

  get split() { return this.hasBefore && this.display.compare === 'split'; }
  get hasBefore() { return this.before.children.length > 0; }
  get hasOverlays() {
    let any = false;
    this.result.traverse((o) => { if (o.isMesh && isOverlay(o)) any = true; });
    return any;
  }
  get hasVertexColors() {
    let any = false;
    this.result.traverse((o) => { if (o.geometry && o.geometry.attributes.color) any = true; });
    return any;
  }

  // Our own materials for surfaces and lines, so the display switches work on any input;
  // overlays (error ellipsoids) keep their translucent material.
  prepare(root) {
    root.traverse((o) => {
      if (o.userData.facetPrepared) return;
      o.userData.facetPrepared = true;
      if (o.isMesh && !isOverlay(o)) {
        if (o.material) o.material.dispose();
        o.material = new THREE.MeshStandardMaterial({
          color: SURFACE_COLOR, roughness: 0.62, metalness: 0.05, side: THREE.DoubleSide,
          polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1,
        });
        const wire = new THREE.LineSegments(new THREE.WireframeGeometry(o.geometry),
          new THREE.LineBasicMaterial({ color: WIRE_COLOR, transparent: true, opacity: 0.55 }));
        wire.userData.facetPrepared = true;
        wire.userData.facetWire = true;
        wire.visible = false;
        o.add(wire);
      } else if (o.isLine && !o.userData.facetWire) {
        if (o.material) o.material.dispose();
        o.material = new THREE.LineBasicMaterial({ color: LINE_COLOR });
      } else if (o.isMesh && isOverlay(o) && o.material) {
        o.material.transparent = true;
        o.material.depthWrite = false;
      }
    });
  }

  /** Display switches: {wireframe, flat, vertexColors, overlays, compare: off|toggle|split, showing: after|before}. */
  setDisplay(opts) {
    const wasSplit = this.split;
    Object.assign(this.display, opts);
    this.applyDisplay();
    if (this.split !== wasSplit) this.frame();
  }

  applyDisplay() {
    const d = this.display;
    for (const root of [this.result, this.before]) {
      root.traverse((o) => {
        if (o.userData.facetWire) { o.visible = d.wireframe; return; }
        if (o.isMesh && isOverlay(o)) { o.visible = d.overlays; return; }
        if (o.isMesh && o.material && o.material.isMeshStandardMaterial) {
          const colors = d.vertexColors && !!o.geometry.attributes.color;
          if (o.material.vertexColors !== colors || o.material.flatShading !== d.flat) {
            o.material.vertexColors = colors;
            o.material.color.set(colors ? 0xffffff : SURFACE_COLOR);
            o.material.flatShading = d.flat;
            o.material.needsUpdate = true;
          }
        }
      });
    }
    const compare = this.hasBefore ? d.compare : 'off';
    this.result.visible = compare !== 'toggle' || d.showing === 'after';
    this.before.visible = compare === 'split' || (compare === 'toggle' && d.showing === 'before');
    this.requestRender();
  }

  /** Frames the camera on what is shown. */
  frame() {
    const box = new THREE.Box3();
    for (const g of [this.result, this.before]) if (g.children.length) box.expandByObject(g);
    if (box.isEmpty()) { this.requestRender(); return; }
    const sphere = box.getBoundingSphere(new THREE.Sphere());
    const r = Math.max(sphere.radius, 1e-6);
    // The narrower of the two fields of view (each half's, side by side) must hold the sphere.
    const size = this.renderer.getSize(new THREE.Vector2());
    const aspect = (this.split ? size.x / 2 : size.x) / size.y;
    const vfov = THREE.MathUtils.degToRad(this.camera.fov);
    const hfov = 2 * Math.atan(Math.tan(vfov / 2) * aspect);
    const dist = r / Math.sin(Math.min(vfov, hfov) / 2) * 1.05;
    const dir = this.camera.position.clone().sub(this.controls.target);
    if (dir.lengthSq() < 1e-12) dir.set(0.6, 0.45, 1);
    dir.normalize();
    this.controls.target.copy(sphere.center);
    this.camera.position.copy(sphere.center).addScaledVector(dir, dist);
    this.camera.near = dist / 100;
    this.camera.far = dist * 100;
    this.camera.updateProjectionMatrix();
    this.controls.update();
    this.requestRender();
  }

  /** The current camera as the subdivide job's `camera` and `viewport` take it. */
  cameraParams() {
    const c = this.camera;
    const up = new THREE.Vector3(0, 1, 0).applyQuaternion(c.quaternion);
    const v = (x) => [x.x, x.y, x.z].map((n) => +n.toPrecision(7));
    const size = this.renderer.getSize(new THREE.Vector2());
    return {
      camera: { eye: v(c.position), target: v(this.controls.target), up: v(up), fov_deg: c.fov, aspect: +c.aspect.toPrecision(6), near: +c.near.toPrecision(6), far: +c.far.toPrecision(6) },
      viewport: [Math.round(size.x), Math.round(size.y)],
    };
  }

  /** Counts of what is shown as the result: vertices, triangles and line segments of what is
   *  on screen (an animation: the frame shown now), uncompressed bytes of all of it. */
  stats() {
    const s = { vertices: 0, triangles: 0, segments: 0, rawBytes: 0 };
    // (a node's own scale, not its world scale: three decomposes a singular matrix as scale 1)
    const hidden = (o) => { for (let p = o; p; p = p.parent) if (!p.visible || p.scale.x === 0) return true; return false; };
    this.result.traverse((o) => {
      if (!o.geometry || o.userData.facetWire || isOverlay(o)) return;
      const g = o.geometry;
      const pos = g.attributes.position;
      if (!pos) return;
      for (const a of Object.values(g.attributes)) s.rawBytes += a.array.byteLength;
      if (g.index) s.rawBytes += g.index.array.byteLength;
      if (hidden(o)) return;  // an animation frame not shown now
      s.vertices += pos.count;
      const n = g.index ? g.index.count : pos.count;
      if (o.isMesh) s.triangles += n / 3;
      else if (o.isLineSegments) s.segments += n / 2;
      else if (o.isLineLoop) s.segments += n;
      else if (o.isLine) s.segments += Math.max(0, n - 1);
    });
    return s;
  }

  // ---- animation (fluid results: one node per frame, shown in turn) ----
  get duration() { return this.clip ? this.clip.duration : 0; }
  get time() { return this.action ? this.action.time : 0; }
  play() {
    if (!this.mixer) return;
    this.playing = true;
    this.lastTick = performance.now();
    this.requestRender();
  }
  pause() { this.playing = false; }
  seek(t) {
    if (!this.mixer) return;
    this.mixer.setTime(Math.min(Math.max(t, 0), this.duration));
    this.requestRender();
    this.emit('time');
  }

  // ---- rendering: on demand (and every frame while playing) ----
  requestRender() {
    if (this.pending) return;
    this.pending = requestAnimationFrame(() => {
      this.pending = 0;
      if (this.playing && this.mixer) {
        const now = performance.now();
        const t = this.action.time + (now - this.lastTick) / 1000;
        this.lastTick = now;
        this.mixer.setTime(this.duration > 0 ? t % this.duration : 0);
        this.emit('time');
        this.requestRender();
      }
      this.render();
    });
  }

  resize() {
    const w = Math.max(1, this.container.clientWidth);
    const h = Math.max(1, this.container.clientHeight);
    this.renderer.setSize(w, h, false);
    this.renderer.domElement.style.width = '100%';
    this.renderer.domElement.style.height = '100%';
    this.requestRender();
  }

  render() {
    const r = this.renderer;
    const size = r.getSize(new THREE.Vector2());
    if (!this.split) {
      r.setScissorTest(false);
      r.setViewport(0, 0, size.x, size.y);
      this.camera.aspect = size.x / size.y;
      this.camera.updateProjectionMatrix();
      r.render(this.scene, this.camera);
      return;
    }
    // Side by side, one camera: before on the left, after on the right.
    const half = Math.floor(size.x / 2);
    this.camera.aspect = half / size.y;
    this.camera.updateProjectionMatrix();
    r.setScissorTest(true);
    for (const [x, showBefore] of [[0, true], [half, false]]) {
      r.setViewport(x, 0, half, size.y);
      r.setScissor(x, 0, half, size.y);
      this.before.visible = showBefore;
      this.result.visible = !showBefore;
      r.render(this.scene, this.camera);
    }
    r.setScissorTest(false);
    this.before.visible = true;
    this.result.visible = true;
  }
}
