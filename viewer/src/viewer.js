// spheremorph's interactive morph viewer: three.js draws the morph's glTF (morph.glb: the merged
// mesh on A with one morph target, B - A) with t as that target's influence, and the two spherical
// maps (sphere_a.glb, sphere_b.glb: each mesh's own triangles on its certified map, the base shape
// of a glb whose morph target is the mesh itself, shown here at influence 0).
//
// Data: the JSON block #sm-data of the page, which `spheremorph morph` fills with those files in
// base64, or .glb files the user opens or drops. Nothing is fetched: Chromium refuses fetch() of
// local files from a file:// page, and the page must open offline by double-click.
//
// Camera: the framing of the rendered frames (render/render.cpp, frame_both): c = centre of the
// axis-aligned box of A and B together, r = the largest distance of a vertex of A or B from c,
// R = margin r, eye = c + d w with w = normalize(view_direction) and d = R / sin(phi / 2), phi the
// field of view of the narrower image side. The page opens with it (and "Reset view" returns to
// it), so the view at t = 0 and t = 1 shows what frames/frame_0000.png and the last frame show;
// tests/test_viewer.cpp compares their silhouettes. Orbit, zoom and pan with OrbitControls.
//
// window.smViewer is the page's state for tests and measurements (see its definition below).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

const scriptStartMs = performance.now();

// The renderer's defaults (render/render.hpp, RenderOptions); a morph's page carries its own.
const DEFAULT_CAMERA = { view_direction: [0.35, 0.3, 1.0], up: [0, 1, 0], field_of_view_deg: 30, margin: 1.05 };
const PLAY_PERIOD_S = 4;  // play runs t 0 -> 1 -> 0 in 4 s, as morph.glb's own animation does
const BACKGROUND = 0x262a31;

const $ = (id) => document.getElementById(id);

// One WebGL renderer (one context: each context costs its start-up and its own shader compiles)
// draws every view into the bottom-left corner of its canvas, which each view then copies into
// its own 2D canvas on the page.
let glRenderer = null;

// One view on the page: its 2D canvas, scene, camera (with a head light fixed to it) and orbit
// controls. Drawn on demand: a view renders only in a frame after something marked it dirty.
class View {
  constructor(canvas) {
    this.canvas = canvas;
    this.context2d = canvas.getContext('2d');
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(BACKGROUND);
    this.camera = new THREE.PerspectiveCamera(30, 1, 0.01, 100);
    // Light from the renderer's eye-space direction (RenderOptions::light_direction), so shading
    // follows the camera as in the frames, plus an ambient term that keeps faces turned away from
    // it well apart from the background (three's Lambert term divides by pi: an ambient of 0.9
    // adds 0.29 of the albedo; tests/test_viewer.cpp tells the surface from the background).
    const head = new THREE.DirectionalLight(0xffffff, 1.8);
    head.position.set(-0.35, 0.55, 0.75);
    this.camera.add(head, head.target);
    this.scene.add(this.camera, new THREE.AmbientLight(0xffffff, 0.9));
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.addEventListener('change', () => this.updateProjection());
    this.content = null;
    this.bounds = null;  // {centre, radius} of what the camera frames
    this.frames = 0;     // renders so far
    this.dirty = false;  // nothing to draw before content: the canvas shows the page's background
    new ResizeObserver(() => this.resize()).observe(canvas);
  }

  // The canvas in device pixels (a new size clears it: it is drawn again; the same size is left alone).
  resize() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(this.canvas.clientWidth * dpr)), h = Math.max(1, Math.round(this.canvas.clientHeight * dpr));
    if (w === this.canvas.width && h === this.canvas.height && this.camera.aspect === w / h) return;
    this.canvas.width = w;
    this.canvas.height = h;
    this.camera.aspect = w / h;
    this.updateProjection();
  }

  // Vertical field of view from the narrower side's (phi), as gluPerspective is set up in
  // render.cpp; near and far around the framed sphere from wherever the camera now is.
  updateProjection() {
    const phi = THREE.MathUtils.degToRad(this.cameraOptions?.field_of_view_deg ?? DEFAULT_CAMERA.field_of_view_deg);
    const aspect = this.camera.aspect;
    const halfY = aspect >= 1 ? Math.tan(phi / 2) : Math.tan(phi / 2) / aspect;
    this.camera.fov = THREE.MathUtils.radToDeg(2 * Math.atan(halfY));
    if (this.bounds) {
      const R = this.bounds.radius * 1.01;
      const dist = this.camera.position.distanceTo(this.bounds.centre);
      this.camera.near = Math.max(dist - R, dist * 1e-3, 1e-6);
      this.camera.far = dist + R;
    }
    this.camera.updateProjectionMatrix();
    this.dirty = !!this.content;
  }

  // Shows object (replacing what was shown), framed around points (flat xyz arrays) as the frames are.
  setContent(object, points, cameraOptions) {
    if (this.content) {
      this.scene.remove(this.content);
      this.content.traverse((o) => {
        o.geometry?.dispose();
        for (const m of [o.material].flat()) m?.dispose?.();
      });
    }
    this.content = object;
    this.scene.add(object);
    this.cameraOptions = cameraOptions;
    this.bounds = boundingSphere(points);
    this.home();
  }

  home() {
    if (!this.bounds) return;
    const o = this.cameraOptions;
    const phi = THREE.MathUtils.degToRad(o.field_of_view_deg);
    const R = o.margin * this.bounds.radius;
    const d = R / Math.sin(phi / 2);
    const w = new THREE.Vector3(...o.view_direction).normalize();
    this.camera.up.set(...o.up).normalize();
    this.camera.position.copy(this.bounds.centre).addScaledVector(w, d);
    this.controls.target.copy(this.bounds.centre);
    this.camera.lookAt(this.bounds.centre);
    this.controls.update();
    this.updateProjection();
  }

  render() {
    if (!this.dirty) return false;
    const w = this.canvas.width, h = this.canvas.height, gl = glRenderer.domElement;
    if (gl.width < w || gl.height < h) glRenderer.setSize(Math.max(gl.width, w), Math.max(gl.height, h), false);
    glRenderer.setViewport(0, 0, w, h);
    glRenderer.setScissor(0, 0, w, h);
    glRenderer.setScissorTest(true);
    glRenderer.render(this.scene, this.camera);
    // The viewport is the bottom-left w x h of the drawing buffer, i.e. rows gl.height - h .. of its image.
    this.context2d.drawImage(gl, 0, gl.height - h, w, h, 0, 0, w, h);
    this.frames += 1;
    this.dirty = false;
    return true;
  }
}

// c = centre of the box of all points, r = the largest distance from c (render.cpp's framing).
function boundingSphere(pointSets) {
  const lo = new THREE.Vector3(Infinity, Infinity, Infinity), hi = new THREE.Vector3(-Infinity, -Infinity, -Infinity);
  const p = new THREE.Vector3();
  for (const a of pointSets)
    for (let i = 0; i < a.length; i += 3) {
      p.set(a[i], a[i + 1], a[i + 2]);
      lo.min(p);
      hi.max(p);
    }
  const centre = lo.clone().add(hi).multiplyScalar(0.5);
  let r2 = 0;
  for (const a of pointSets)
    for (let i = 0; i < a.length; i += 3) r2 = Math.max(r2, p.set(a[i], a[i + 1], a[i + 2]).distanceToSquared(centre));
  return { centre, radius: r2 > 0 ? Math.sqrt(r2) : 1 };
}

// The first mesh of a glTF scene, preferring one with a morph target.
function findMesh(root) {
  let any = null, morphing = null;
  root.traverse((o) => {
    if (!o.isMesh) return;
    any ??= o;
    if (!morphing && o.morphTargetInfluences?.length) morphing = o;
  });
  return morphing ?? any;
}

// World positions of a mesh's base shape and, when it has one, of its first morph target at
// influence 1 (glTF targets are displacements: morphTargetsRelative).
function shapePositions(mesh) {
  mesh.updateWorldMatrix(true, false);
  const g = mesh.geometry, base = g.attributes.position;
  const target = g.morphAttributes.position?.[0];
  const v = new THREE.Vector3();
  const toWorld = (withTarget) => {
    const out = new Float32Array(base.count * 3);
    for (let i = 0; i < base.count; i++) {
      v.fromBufferAttribute(base, i);
      if (withTarget) {
        if (!g.morphTargetsRelative) v.set(0, 0, 0);
        v.x += target.getX(i);
        v.y += target.getY(i);
        v.z += target.getZ(i);
      }
      v.applyMatrix4(mesh.matrixWorld);
      out[3 * i] = v.x;
      out[3 * i + 1] = v.y;
      out[3 * i + 2] = v.z;
    }
    return out;
  };
  return target ? [toWorld(false), toWorld(true)] : [toWorld(false)];
}

function parseGlb(buffer) {
  return new Promise((resolve, reject) => new GLTFLoader().parse(buffer, '', resolve, reject));
}

function base64ToArrayBuffer(text) {
  const bin = atob(text);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return bytes.buffer;
}

// --- the page ------------------------------------------------------------------------------------

const state = {
  t: 0,
  playing: false,
  playPhase: 0,         // in [0, 1): position in the 0 -> 1 -> 0 cycle
  wireframe: false,
  morph: null,          // {mesh, vertices, faces, hasTarget}
  spheres: [null, null],
  source: 'none',       // 'embedded', 'files' or 'none'
};
let views = null;

const smViewer = {
  ready: false,   // the page has drawn what it was given (or, with nothing given, its empty views)
  error: null,    // the message of a failed load
  timings: {},    // milliseconds since navigation start (performance.now())
  // The viewer's state as a test reads it.
  state() {
    const m = state.morph;
    return {
      source: state.source,
      t: state.t,
      slider: Number($('t').value),
      influence: m?.mesh.morphTargetInfluences?.[0] ?? null,
      playing: state.playing,
      wireframe: state.wireframe,
      morph: m && { vertices: m.vertices, faces: m.faces, hasTarget: m.hasTarget },
      spheres: state.spheres.map((s) => s && { vertices: s.vertices, faces: s.faces, maxRadiusError: s.maxRadiusError }),
      frames: views ? views.map((v) => v.frames) : [],
      background: '#' + new THREE.Color(BACKGROUND).getHexString(),
    };
  },
  // Resolves once every view has drawn its pending changes and the browser has shown them.
  rendered() {
    return new Promise((resolve) => {
      const check = () => (views.some((v) => v.dirty) ? requestAnimationFrame(check) : requestAnimationFrame(() => resolve()));
      requestAnimationFrame(check);
    });
  },
};
window.smViewer = smViewer;

function showError(message) {
  smViewer.error = message;
  const box = $('error');
  box.textContent = message;
  box.hidden = false;
  console.error('spheremorph viewer: ' + message);
}

function setT(t) {
  state.t = Math.min(1, Math.max(0, t));
  $('t').value = String(state.t);
  $('t-value').textContent = state.t.toFixed(3);
  const m = state.morph;
  if (m?.hasTarget) {
    m.mesh.morphTargetInfluences[0] = state.t;
    views[0].dirty = true;
  }
}

function setPlaying(on) {
  state.playing = on && !!state.morph?.hasTarget;
  // Continue the cycle from the current t, on its rising half.
  if (state.playing) state.playPhase = state.t / 2;
  $('play').textContent = state.playing ? 'Pause' : 'Play';
}

function setWireframe(on) {
  state.wireframe = on;
  $('wireframe').checked = on;
  if (state.morph) {
    for (const m of [state.morph.mesh.material].flat()) m.wireframe = on;
    views[0].dirty = true;
  }
}

function showMorph(gltf, camera) {
  const mesh = findMesh(gltf.scene);
  if (!mesh) throw new Error('the glTF file has no mesh');
  const g = mesh.geometry;
  const hasTarget = !!(mesh.morphTargetInfluences?.length && g.morphAttributes.position?.length);
  state.morph = {
    mesh,
    hasTarget,
    vertices: g.attributes.position.count,
    faces: (g.index ? g.index.count : g.attributes.position.count) / 3,
  };
  views[0].setContent(gltf.scene, shapePositions(mesh), camera);
  $('t').disabled = !hasTarget;
  $('play').disabled = !hasTarget;
  $('drop-hint').hidden = true;
  setWireframe(state.wireframe);
  setT(hasTarget ? state.t : 0);
  if (!hasTarget) showError('this glTF file has no morph target: it is shown as it is, and t does nothing');
}

// A sphere map: its base shape (the map) with its triangles' edges drawn over it.
function showSphere(index, gltf, camera) {
  const mesh = findMesh(gltf.scene);
  if (!mesh) throw new Error('the sphere glTF file has no mesh');
  if (mesh.morphTargetInfluences) mesh.morphTargetInfluences.fill(0);
  const g = mesh.geometry;
  mesh.material = new THREE.MeshStandardMaterial({
    color: 0x8fa9c9, roughness: 0.7, metalness: 0, side: THREE.DoubleSide,
    polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1,
  });
  const edges = new THREE.LineSegments(new THREE.WireframeGeometry(g),
                                       new THREE.LineBasicMaterial({ color: 0x1b2430, transparent: true, opacity: 0.6 }));
  mesh.add(edges);
  const [points] = shapePositions(mesh);
  let maxRadiusError = 0;
  for (let i = 0; i < points.length; i += 3)
    maxRadiusError = Math.max(maxRadiusError, Math.abs(Math.hypot(points[i], points[i + 1], points[i + 2]) - 1));
  state.spheres[index] = {
    vertices: g.attributes.position.count,
    faces: (g.index ? g.index.count : g.attributes.position.count) / 3,
    maxRadiusError,
  };
  views[index + 1].setContent(gltf.scene, [points], camera);
  $(index === 0 ? 'sphere-a-empty' : 'sphere-b-empty').hidden = true;
}

// Loads {morph, sphere_a, sphere_b} (ArrayBuffers, the spheres optional) and draws them.
async function load(buffers, camera, source) {
  smViewer.ready = false;
  document.body.dataset.state = 'loading';
  $('error').hidden = true;
  const t0 = performance.now();
  const [morph, sa, sb] = await Promise.all([buffers.morph, buffers.sphere_a, buffers.sphere_b]
                                                .map((b) => (b ? parseGlb(b) : null)));
  smViewer.timings.parse_ms = performance.now() - t0;
  state.source = source;
  if (morph) showMorph(morph, camera);
  if (sa) showSphere(0, sa, camera);
  if (sb) showSphere(1, sb, camera);
  await smViewer.rendered();
  // One pixel read back waits for the GPU: the first frame is on the page by now.
  views[0].context2d.getImageData(0, 0, 1, 1);
  smViewer.timings.first_frame_ms ??= performance.now();
  smViewer.ready = true;
  document.body.dataset.state = 'ready';
}

// Files the user opened or dropped: sphere_a*.glb and sphere_b*.glb go to the side panels, any
// other .glb to the main view.
async function loadFiles(fileList) {
  const buffers = {};
  const names = [];
  for (const f of fileList) {
    const key = /sphere_a/i.test(f.name) ? 'sphere_a' : /sphere_b/i.test(f.name) ? 'sphere_b' : 'morph';
    buffers[key] = await f.arrayBuffer();
    names.push(f.name);
  }
  if (!buffers.morph && !state.morph) {
    showError('no morph glTF among ' + names.join(', ') + ' (the morph is morph.glb; sphere_a/b.glb are its sphere maps)');
    return;
  }
  $('title').textContent = names.join(', ');
  await load(buffers, DEFAULT_CAMERA, 'files');
}

function readEmbeddedData() {
  const text = $('sm-data').textContent.trim();
  if (!text.startsWith('{')) return null;  // the page as built, without a morph in it
  return JSON.parse(text);
}

function wireControls() {
  $('t').addEventListener('input', (e) => {
    setPlaying(false);
    setT(Number(e.target.value));
  });
  $('play').addEventListener('click', () => setPlaying(!state.playing));
  $('wireframe').addEventListener('change', (e) => setWireframe(e.target.checked));
  $('reset-view').addEventListener('click', () => views.forEach((v) => v.home()));
  $('files').addEventListener('change', (e) => loadFiles(e.target.files).catch((err) => showError(String(err?.message ?? err))));
  document.addEventListener('keydown', (e) => {
    if (e.code === 'Space' && e.target.tagName !== 'INPUT' && e.target.tagName !== 'BUTTON') {
      e.preventDefault();
      setPlaying(!state.playing);
    }
  });
  window.addEventListener('dragover', (e) => {
    e.preventDefault();
    document.body.classList.add('dragging');
  });
  window.addEventListener('dragleave', () => document.body.classList.remove('dragging'));
  window.addEventListener('drop', (e) => {
    e.preventDefault();
    document.body.classList.remove('dragging');
    loadFiles(e.dataTransfer.files).catch((err) => showError(String(err?.message ?? err)));
  });
}

function tick(now) {
  if (state.playing) {
    const dt = tick.last === undefined ? 0 : (now - tick.last) / 1000;
    state.playPhase = (state.playPhase + dt / PLAY_PERIOD_S) % 1;
    setT(state.playPhase < 0.5 ? 2 * state.playPhase : 2 - 2 * state.playPhase);
  }
  tick.last = now;
  for (const v of views) v.render();
  requestAnimationFrame(tick);
}

async function main() {
  smViewer.timings.script_start_ms = scriptStartMs;
  try {
    glRenderer = new THREE.WebGLRenderer({ antialias: true });
    glRenderer.setPixelRatio(1);  // the views' canvases are sized in device pixels already
    views = [$('morph-canvas'), $('sphere-a-canvas'), $('sphere-b-canvas')].map((c) => new View(c));
  } catch (err) {
    showError('this browser could not start WebGL: ' + (err?.message ?? err));
    return;
  }
  wireControls();
  requestAnimationFrame(tick);
  const data = readEmbeddedData();
  if (!data) {
    await smViewer.rendered();
    smViewer.ready = true;
    document.body.dataset.state = 'empty';
    return;
  }
  if (data.title) {
    $('title').textContent = data.title;
    document.title = data.title + ' - spheremorph viewer';
  }
  $('details').textContent = (data.details ?? []).map(([k, v]) => k + ': ' + v).join('\n');
  const t0 = performance.now();
  const buffers = {};
  for (const key of ['morph', 'sphere_a', 'sphere_b']) if (data[key]) buffers[key] = base64ToArrayBuffer(data[key]);
  smViewer.timings.decode_ms = performance.now() - t0;
  await load(buffers, { ...DEFAULT_CAMERA, ...data.camera }, 'embedded');
}

main().catch((err) => showError(String(err?.stack ?? err)));
