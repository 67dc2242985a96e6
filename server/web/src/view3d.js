// The 3-D view of a finished job's packing (three.js): the particles as one InstancedMesh of
// spheres coloured by height or contact count, the force network as bonds (one InstancedMesh of
// cylinders) coloured by f_n / <f_n> above a threshold, and a slab through the packing (the
// thin slice of Silbert et al., PRE 66 061303, Fig. 13). Drag rotates, the wheel zooms.
import * as THREE from './three.module.min.js';
import { request } from './api.js';
import { h, num } from './util.js';

/** Parses CSV with a header line into {columns, rows of strings}; numbers are parsed later. */
function parseCsv(text) {
  const lines = text.split('\n').filter((l) => l.length);
  return { columns: lines[0].split(','), rows: lines.slice(1).map((l) => l.split(',')) };
}

async function fetchCsv(path) {
  const response = await request(path);
  if (!response.ok) throw new Error(`${path}: HTTP ${response.status}`);
  return parseCsv(await response.text());
}

/** A colour of the viridis-like ramp for t in [0, 1]. */
function ramp(t, stops) {
  const x = Math.max(0, Math.min(1, t)) * (stops.length - 1);
  const k = Math.min(stops.length - 2, Math.floor(x));
  const f = x - k;
  const a = stops[k], b = stops[k + 1];
  return new THREE.Color(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]));
}
const kViridis = [[0.267, 0.005, 0.329], [0.231, 0.322, 0.545], [0.128, 0.567, 0.551], [0.369, 0.789, 0.383], [0.993, 0.906, 0.144]];
const kHot = [[0.2, 0.2, 0.6], [0.9, 0.6, 0.1], [0.9, 0.1, 0.1], [0.3, 0.0, 0.0]];

/** Reads the packing (particles and contacts CSV) of a succeeded job. */
export async function loadPacking(id) {
  const [p, c] = await Promise.all([fetchCsv(`/v1/jobs/${id}/particles?format=csv`), fetchCsv(`/v1/jobs/${id}/contacts?format=csv`)]);
  const pc = Object.fromEntries(p.columns.map((n, k) => [n, k]));
  const cc = Object.fromEntries(c.columns.map((n, k) => [n, k]));
  const index = new Map();
  const particles = p.rows.map((r, k) => {
    index.set(Number(r[pc.id]), k);
    return { x: +r[pc.x], y: +r[pc.y], z: +r[pc.z], radius: +r[pc.radius], frozen: r[pc.frozen] === '1', contacts: 0 };
  });
  const contacts = [];
  for (const r of c.rows) {
    const i = index.get(Number(r[cc.i]));
    const j = r[cc.j] === '' ? null : index.get(Number(r[cc.j]));
    const fn = Math.hypot(+r[cc.fnx], +r[cc.fny], +r[cc.fnz]);
    if (i !== undefined) particles[i].contacts++;
    if (j !== null && j !== undefined) particles[j].contacts++;
    contacts.push({ i, j, fn, cx: +r[cc.cx], cy: +r[cc.cy], cz: +r[cc.cz] });
  }
  const meanFn = contacts.length ? contacts.reduce((s, x) => s + x.fn, 0) / contacts.length : 1;
  return { particles, contacts, meanFn: meanFn || 1 };
}

/** The periodic lengths [Lx, Ly] of a job's scene (null for a cylinder). */
function periodicLengths(params) {
  if (!params || params.scene === 'cylinder') return null;
  return params.box ?? [10, 10];
}

/** Draws the packing of job `id` (its parameters `params`) into `box` with its controls. */
export async function packingView(box, id, params) {
  const periods = periodicLengths(params);
  box.replaceChildren(h('p', { class: 'muted' }, 'loading the packing…'));
  const { particles, contacts, meanFn } = await loadPacking(id);
  const width = 760, height = 520;
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.setSize(width, height);
  renderer.setClearColor(0xf4f5f7);
  renderer.domElement.id = 'view3d';
  const scene = new THREE.Scene();
  scene.add(new THREE.AmbientLight(0xffffff, 0.55));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  scene.add(sun);

  const lo = new THREE.Vector3(Infinity, Infinity, Infinity), hi = new THREE.Vector3(-Infinity, -Infinity, -Infinity);
  for (const p of particles) { lo.min(new THREE.Vector3(p.x, p.y, p.z)); hi.max(new THREE.Vector3(p.x, p.y, p.z)); }
  if (!particles.length) { lo.set(0, 0, 0); hi.set(1, 1, 1); }
  const centre = lo.clone().add(hi).multiplyScalar(0.5);
  const size = Math.max(hi.x - lo.x, hi.y - lo.y, hi.z - lo.z, 1);
  const maxContacts = Math.max(1, ...particles.map((p) => p.contacts));

  const sphere = new THREE.SphereGeometry(1, 16, 12);
  const spheres = new THREE.InstancedMesh(sphere, new THREE.MeshLambertMaterial(), Math.max(1, particles.length));
  const cylinder = new THREE.CylinderGeometry(1, 1, 1, 8, 1);
  const bondList = contacts.filter((c) => c.j !== null && c.j !== undefined && c.i !== undefined);
  const bonds = new THREE.InstancedMesh(cylinder, new THREE.MeshLambertMaterial(), Math.max(1, bondList.length));
  scene.add(spheres, bonds);

  const camera = new THREE.PerspectiveCamera(40, width / height, 0.05, size * 50);
  camera.up.set(0, 0, 1);
  let theta = -Math.PI / 2.6, phi = 1.2, distance = size * 1.7;
  function place() {
    camera.position.set(centre.x + distance * Math.sin(phi) * Math.cos(theta),
      centre.y + distance * Math.sin(phi) * Math.sin(theta), centre.z + distance * Math.cos(phi));
    camera.lookAt(centre);
    sun.position.copy(camera.position).add(new THREE.Vector3(0, 0, size));
  }

  const colourBy = h('select', { id: 'view-colour' }, h('option', { value: 'height' }, 'height z'), h('option', { value: 'contacts' }, 'contact count'));
  const threshold = h('input', { id: 'view-threshold', type: 'range', min: 0, max: 5, step: 0.1, value: 1 });
  const thresholdText = h('span', { class: 'muted' });
  const showSpheres = h('input', { id: 'view-spheres', type: 'checkbox', checked: true });
  const seeThrough = h('input', { id: 'view-see-through', type: 'checkbox' });
  const showBonds = h('input', { id: 'view-bonds', type: 'checkbox', checked: true });
  const slice = h('input', { id: 'view-slice', type: 'checkbox' });
  const sliceAt = h('input', { id: 'view-slice-at', type: 'range', min: lo.y, max: hi.y, step: 0.1, value: centre.y });
  const sliceWidth = h('input', { id: 'view-slice-width', type: 'number', min: 0.5, max: 100, step: 0.5, value: 4 });
  const info = h('p', { class: 'muted', id: 'view-info' });

  const matrix = new THREE.Matrix4();
  const q = new THREE.Quaternion();
  const yAxis = new THREE.Vector3(0, 1, 0);
  function inSlab(y) {
    return !slice.checked || Math.abs(y - Number(sliceAt.value)) <= Number(sliceWidth.value) / 2;
  }
  function rebuild() {
    spheres.material.transparent = seeThrough.checked;
    spheres.material.opacity = seeThrough.checked ? 0.25 : 1;
    spheres.material.depthWrite = !seeThrough.checked;
    spheres.material.needsUpdate = true;
    let n = 0;
    for (const p of particles) {
      if (!showSpheres.checked || !inSlab(p.y)) continue;
      matrix.makeScale(p.radius, p.radius, p.radius).setPosition(p.x, p.y, p.z);
      spheres.setMatrixAt(n, matrix);
      const t = colourBy.value === 'height' ? (p.z - lo.z) / Math.max(1e-9, hi.z - lo.z) : p.contacts / maxContacts;
      spheres.setColorAt(n, p.frozen ? new THREE.Color(0.55, 0.55, 0.55) : ramp(t, kViridis));
      n++;
    }
    spheres.count = n;
    spheres.instanceMatrix.needsUpdate = true;
    if (spheres.instanceColor) spheres.instanceColor.needsUpdate = true;
    const fcut = Number(threshold.value);
    let m = 0;
    for (const c of bondList) {
      const f = c.fn / meanFn;
      if (!showBonds.checked || f < fcut || !inSlab(c.cy)) continue;
      const a = particles[c.i];
      // from i's centre through the contact point (its nearest periodic image, as the point is
      // stored inside the cell) to the image of j's centre
      let dx = c.cx - a.x, dy = c.cy - a.y;
      if (periods) {
        dx -= periods[0] * Math.round(dx / periods[0]);
        dy -= periods[1] * Math.round(dy / periods[1]);
      }
      const from = new THREE.Vector3(a.x, a.y, a.z);
      const to = new THREE.Vector3(a.x + 2 * dx, a.y + 2 * dy, 2 * c.cz - a.z);
      const dir = to.clone().sub(from);
      const length = dir.length();
      q.setFromUnitVectors(yAxis, dir.normalize());
      const r = Math.min(0.25, 0.04 + 0.04 * f);
      matrix.compose(from.clone().add(to).multiplyScalar(0.5), q, new THREE.Vector3(r, length, r));
      bonds.setMatrixAt(m, matrix);
      bonds.setColorAt(m, ramp((f - fcut) / Math.max(1e-9, 5 - fcut), kHot));
      m++;
    }
    bonds.count = m;
    bonds.instanceMatrix.needsUpdate = true;
    if (bonds.instanceColor) bonds.instanceColor.needsUpdate = true;
    thresholdText.textContent = `f_n / <f_n> ≥ ${num(fcut, 2)}`;
    info.textContent = `${n} of ${particles.length} particles, ${m} of ${bondList.length} bonds shown; <f_n> = ${num(meanFn)} m g`;
    draw();
  }
  function draw() {
    place();
    renderer.render(scene, camera);
    box.dataset.rendered = String((Number(box.dataset.rendered) || 0) + 1);
  }
  for (const el of [colourBy, threshold, showSpheres, seeThrough, showBonds, slice, sliceAt, sliceWidth]) el.addEventListener('input', rebuild);

  let drag = null;
  renderer.domElement.addEventListener('pointerdown', (e) => { drag = { x: e.clientX, y: e.clientY }; renderer.domElement.setPointerCapture(e.pointerId); });
  renderer.domElement.addEventListener('pointerup', () => { drag = null; });
  renderer.domElement.addEventListener('pointermove', (e) => {
    if (!drag) return;
    theta -= (e.clientX - drag.x) * 0.01;
    phi = Math.max(0.05, Math.min(Math.PI - 0.05, phi - (e.clientY - drag.y) * 0.01));
    drag = { x: e.clientX, y: e.clientY };
    draw();
  });
  renderer.domElement.addEventListener('wheel', (e) => {
    e.preventDefault();
    distance = Math.max(size * 0.2, Math.min(size * 20, distance * Math.exp(e.deltaY * 0.001)));
    draw();
  }, { passive: false });

  box.replaceChildren(
    h('div', { class: 'view-controls' },
      h('label', {}, 'colour ', colourBy),
      h('label', {}, showSpheres, ' spheres'), h('label', {}, seeThrough, ' see-through'),
      h('label', {}, showBonds, ' bonds '), h('label', {}, 'threshold ', threshold), thresholdText,
      h('label', {}, slice, ' slab at y = ', sliceAt), h('label', {}, 'width ', sliceWidth, ' d')),
    renderer.domElement, info);
  rebuild();
}
