// lobes explore: the page. It computes no reflectance of its own: every value it plots comes from
// the server's API (the lobes library, as the CLI calls it), and the lit view runs the project's
// GLSL library (`lobes::glsl::fragment_library` for the gles300 target, from /api/glsl: the
// library, the material's uniforms as the API lists them, and `lobes_shade`, the shading of `lobes
// export-glsl`) under a main that ray-casts the object. This file draws, and keeps the page's state in
// the URL.

const MAX_SLOTS = 4;
const SLOT_COLOURS = ['#1f5fbf', '#c2410c', '#15803d', '#7e22ce'];
// Rec. 709 luminance weights, as `lobes plot` uses for its luminance curves.
const LUM = [0.2126, 0.7152, 0.0722];
// The lit view's scene, the race scene's camera (scenes/bench-sphere.toml): camera at (0, 0, 4)
// looking at the origin, +y up, 30 degrees across the width; the point light at distance 5.
const CAMERA = [0, 0, 4];
const FOV_DEG = 30;
const LIGHT_DISTANCE = 5;
// light_intensity / distance^2 = 1 at the object's centre: radiance 1 before exposure.
const LIGHT_INTENSITY = LIGHT_DISTANCE * LIGHT_DISTANCE;
// Polar plots: one sample per degree from -90 to 90.
const POLAR_STEPS = 181;
// Log-scale plots show four decades below the maximum.
const DECADES = 4;
// Live albedo: every 5 degrees, 2^14 samples each (the server's `lobes albedo` estimator).
const ALBEDO_ANGLES = Array.from({ length: 19 }, (_, i) => i * 5);
const ALBEDO_SAMPLES = 1 << 14;
// 3D lobe grid and theta_h / theta_d slice sizes.
const LOBE_GRID = [32, 64];
const SLICE_SIZE = 128;

const $ = (id) => document.getElementById(id);
const lum = (f, k) => LUM[0] * f[3 * k] + LUM[1] * f[3 * k + 1] + LUM[2] * f[3 * k + 2];
const deg = Math.PI / 180;
const spherical = (theta, phi) => [Math.sin(theta) * Math.cos(phi), Math.sin(theta) * Math.sin(phi), Math.cos(theta)];

class ApiError extends Error {
  constructor(error) {
    super(error.text);
    this.error = error;
  }
}

async function api(route, body) {
  const init = body === undefined ? {} : { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) };
  const r = await fetch('/api/' + route, init);
  const v = await r.json();
  if (!r.ok) throw new ApiError(v.error);
  return v;
}

const state = {
  models: {},
  presets: {},
  session: null,
  files: [],
  // Each slot: { material (completed table), json, toml, glslError }.
  slots: [],
  active: 0,
  view: { theta_i: 45, phi_i: 0, light: [-0.45, 0.55, 0.7], rotation: 0, exposure: 0, object: 'sphere', lighting: 'point', log: false },
  draft: null,
  // Data of the last plots, kept for the tests and for redraws: per slot.
  polar: [],
  albedo: [],
  lobe: null,
  slice: null,
};

// ---- URL state ----

function saveUrl() {
  const s = { slots: state.slots.map((x) => x.material), active: state.active, view: state.view };
  history.replaceState(null, '', '#' + encodeURIComponent(JSON.stringify(s)));
}

function loadUrl() {
  if (location.hash.length < 2) return null;
  try {
    const s = JSON.parse(decodeURIComponent(location.hash.slice(1)));
    if (!Array.isArray(s.slots) || s.slots.length === 0) return null;
    return s;
  } catch (e) {
    status(`the link's state is not readable (${e.message}); starting afresh`);
    return null;
  }
}

function status(text) {
  $('status').textContent = text;
}

// ---- Materials ----

// Requests and timers under way; the tests wait until there are none.
let inflight = 0;
let commitTimer = null;
let refreshTimer = null;
let textTimer = null;

// Latest-wins request tokens: an answer to an older request than the slot's latest is dropped.
const tokens = [];

async function setMaterial(i, value) {
  const token = (tokens[i] = (tokens[i] || 0) + 1);
  const v = await api('material', { material: value });
  if (token !== tokens[i]) return false;
  state.slots[i] = { material: v.material, json: v.json, toml: v.toml, glslError: v.glsl_error, info: v.info };
  return true;
}

function showError(e) {
  const el = $('error');
  if (e) {
    el.textContent = e.message;
    el.hidden = false;
  } else {
    el.hidden = true;
    el.textContent = '';
  }
}

// Applies a value to the active slot; `rebuild` regenerates the controls (after a structural
// change: model, choice, lobe count), `keepText` leaves the text box as the user typed it.
async function applyActive(value, options = {}) {
  inflight++;
  try {
    await applyNow(value, options);
  } finally {
    inflight--;
  }
}

async function applyNow(value, { rebuild = false, keepText = false }) {
  try {
    if (!(await setMaterial(state.active, value))) return;
    showError(null);
  } catch (e) {
    showError(e);
    return;
  }
  const slot = state.slots[state.active];
  state.draft = structuredClone(slot.material);
  if (!keepText) showText();
  if (rebuild) buildPanel();
  else $('citation').textContent = citation(slot.material.model);
  saveUrl();
  refresh();
}

function citation(model) {
  const m = state.models[model];
  return m ? `${m.title}. ${m.citation}` : '';
}

function showText() {
  const slot = state.slots[state.active];
  const kind = document.querySelector('input[name=textkind]:checked').value;
  $('text').value = kind === 'toml' ? slot.toml : slot.json;
}

// ---- The material panel, generated from the parameter tables ----

function buildSlots() {
  const box = $('slots');
  box.replaceChildren();
  state.slots.forEach((s, i) => {
    const b = document.createElement('button');
    b.setAttribute('role', 'tab');
    b.setAttribute('aria-selected', String(i === state.active));
    const sw = document.createElement('span');
    sw.className = 'swatch';
    sw.style.background = SLOT_COLOURS[i];
    b.append(sw, `${i + 1}: ${s.material.model}`);
    b.onclick = () => {
      state.active = i;
      state.draft = structuredClone(s.material);
      buildPanel();
      showText();
      saveUrl();
    };
    box.append(b);
  });
  if (state.slots.length < MAX_SLOTS) {
    const add = document.createElement('button');
    add.textContent = '+ compare';
    add.title = 'Compare: add a copy of this material';
    add.onclick = () => {
      state.slots.push(structuredClone(state.slots[state.active]));
      state.active = state.slots.length - 1;
      buildPanel();
      saveUrl();
      refresh();
    };
    box.append(add);
  }
  if (state.slots.length > 1) {
    const rm = document.createElement('button');
    rm.textContent = 'remove';
    rm.onclick = () => {
      state.slots.splice(state.active, 1);
      state.active = Math.min(state.active, state.slots.length - 1);
      state.draft = structuredClone(state.slots[state.active].material);
      buildPanel();
      showText();
      saveUrl();
      refresh();
    };
    box.append(rm);
  }
}

function buildPanel() {
  buildSlots();
  const m = state.draft;
  $('model').value = m.model;
  const preset = Object.entries(state.presets).find(([, p]) => JSON.stringify(p.material) === JSON.stringify(m));
  $('preset').value = preset ? preset[0] : '';
  $('citation').textContent = citation(m.model);
  const box = $('controls');
  box.replaceChildren();
  buildParams(box, state.models[m.model].params, m);
}

// Slider position (0..1000) to value and back: logarithmic for wide positive ranges, log(1 + x)
// for ranges from 0 over several decades (exponents), linear otherwise.
function scale(p) {
  const lo = p.min, hi = p.max;
  if (lo > 0 && hi / lo > 100) {
    return { to: (s) => lo * Math.pow(hi / lo, s / 1000), from: (v) => (1000 * Math.log(v / lo)) / Math.log(hi / lo) };
  }
  if (lo === 0 && hi > 100) {
    const L = Math.log1p(hi);
    return { to: (s) => Math.expm1((s / 1000) * L), from: (v) => (1000 * Math.log1p(Math.max(v, 0))) / L };
  }
  return { to: (s) => lo + ((hi - lo) * s) / 1000, from: (v) => (1000 * (v - lo)) / (hi - lo) };
}

const round = (x) => Number(x.toPrecision(5));
const toSrgb = (x) => {
  const c = Math.min(Math.max(x, 0), 1);
  return c <= 0.0031308 ? 12.92 * c : 1.055 * Math.pow(c, 1 / 2.4) - 0.055;
};
const fromSrgb = (c) => (c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4));
const hex = (rgb) => '#' + rgb.map((x) => Math.round(toSrgb(x) * 255).toString(16).padStart(2, '0')).join('');

// Debounced commit of the draft: slider moves arrive faster than answers.
function commit(rebuild = false) {
  clearTimeout(commitTimer);
  const value = structuredClone(state.draft);
  commitTimer = setTimeout(() => {
    commitTimer = null;
    applyActive(value, { rebuild });
  }, rebuild ? 0 : 15);
}

function numberControl(p, get, set) {
  const sc = scale(p);
  const range = document.createElement('input');
  range.type = 'range';
  range.min = 0;
  range.max = 1000;
  range.step = 1;
  range.setAttribute('aria-label', p.name);
  const num = document.createElement('input');
  num.type = 'number';
  num.step = 'any';
  num.setAttribute('aria-label', p.name + ' value');
  const show = () => {
    const v = get();
    range.value = String(Math.round(sc.from(v)));
    num.value = String(v);
  };
  range.oninput = () => {
    set(round(sc.to(Number(range.value))));
    num.value = String(get());
    commit();
  };
  num.onchange = () => {
    set(num.value === '' ? NaN : Number(num.value));
    range.value = String(Math.round(sc.from(get())));
    commit();
  };
  show();
  return [range, num];
}

function row(label, title, ...inputs) {
  const div = document.createElement('div');
  div.className = 'param';
  const l = document.createElement('label');
  l.textContent = label;
  l.title = title;
  div.append(l, ...inputs);
  return div;
}

function visible(p, table) {
  return !p.only_when || p.only_when.values.includes(table[p.only_when.key]);
}

function defaultOf(p) {
  if (p.default !== null) return structuredClone(p.default);
  if (p.kind === 'rgb') return [p.min, p.min, p.min].map((x) => Math.max(x, 0.5));
  return Math.max(p.min, Math.min(p.max, 1));
}

function buildParams(box, params, table) {
  for (const p of params) {
    if (!visible(p, table)) continue;
    const title = `${p.meaning} (${p.allowed})`;
    const optional = p.default === null && !p.required;
    let toggle = null;
    if (optional) {
      toggle = document.createElement('input');
      toggle.type = 'checkbox';
      toggle.checked = p.name in table;
      toggle.title = `use ${p.name}`;
      toggle.setAttribute('aria-label', `use ${p.name}`);
      toggle.onchange = () => {
        if (toggle.checked) table[p.name] = defaultOf(p);
        else delete table[p.name];
        commit(true);
      };
    }
    const present = p.name in table;
    if (p.kind === 'number') {
      if (!present && !optional) table[p.name] = defaultOf(p);
      const inputs = present || !optional ? numberControl(p, () => table[p.name], (v) => (table[p.name] = v)) : [document.createElement('span')];
      box.append(row(p.name, title, ...(toggle ? [wrap(toggle, inputs[0])] : [inputs[0]]), inputs[1] || document.createElement('span')));
    } else if (p.kind === 'rgb') {
      if (!present && !optional) table[p.name] = defaultOf(p);
      const cell = document.createElement('div');
      cell.className = 'rgb';
      if (toggle) cell.append(toggle);
      if (p.name in table) {
        const rgb = table[p.name];
        const colour = document.createElement('input');
        colour.type = 'color';
        colour.value = hex(rgb);
        colour.setAttribute('aria-label', p.name + ' colour');
        const nums = [0, 1, 2].map((c) => {
          const n = document.createElement('input');
          n.type = 'number';
          n.step = 'any';
          n.value = String(rgb[c]);
          n.setAttribute('aria-label', `${p.name} ${'rgb'[c]}`);
          n.onchange = () => {
            rgb[c] = n.value === '' ? NaN : Number(n.value);
            colour.value = hex(rgb);
            commit();
          };
          return n;
        });
        colour.oninput = () => {
          const v = colour.value;
          [1, 3, 5].forEach((k, c) => {
            rgb[c] = round(fromSrgb(parseInt(v.slice(k, k + 2), 16) / 255));
            nums[c].value = String(rgb[c]);
          });
          commit();
        };
        cell.append(colour, ...nums);
      }
      box.append(row(p.name, title, cell, document.createElement('span')));
    } else if (p.kind === 'choice') {
      const sel = document.createElement('select');
      sel.setAttribute('aria-label', p.name);
      for (const c of p.choices) sel.add(new Option(c, c));
      sel.value = table[p.name] ?? p.default;
      sel.onchange = () => {
        table[p.name] = sel.value;
        commit(true);
      };
      box.append(row(p.name, title, sel, document.createElement('span')));
    } else if (p.kind === 'material') {
      const fs = document.createElement('fieldset');
      const lg = document.createElement('legend');
      lg.textContent = `${p.name}: ${p.meaning}`;
      const sel = document.createElement('select');
      sel.setAttribute('aria-label', `${p.name} model`);
      for (const name of Object.keys(state.models)) if (name !== 'measured' || state.files.length) sel.add(new Option(name, name));
      const inner = typeof table[p.name] === 'object' ? table[p.name] : { model: 'lambert' };
      table[p.name] = inner;
      sel.value = inner.model;
      sel.onchange = () => {
        table[p.name] = { model: sel.value };
        if (sel.value === 'measured') table[p.name].file = state.files[0];
        commit(true);
      };
      fs.append(lg, sel);
      buildParams(fs, state.models[inner.model].params, inner);
      box.append(fs);
    } else if (p.kind === 'list') {
      const items = Array.isArray(table[p.name]) ? table[p.name] : (table[p.name] = []);
      items.forEach((item, k) => {
        const fs = document.createElement('fieldset');
        const lg = document.createElement('legend');
        lg.textContent = `${p.name} ${k + 1}`;
        fs.append(lg);
        if (items.length > p.min) {
          const rm = document.createElement('button');
          rm.textContent = `remove ${p.name} ${k + 1}`;
          rm.onclick = () => {
            items.splice(k, 1);
            commit(true);
          };
          fs.append(rm);
        }
        buildParams(fs, p.rows, item);
        box.append(fs);
      });
      if (items.length < p.max) {
        const add = document.createElement('button');
        add.textContent = `add ${p.name}`;
        add.onclick = () => {
          items.push(items.length ? structuredClone(items[items.length - 1]) : {});
          commit(true);
        };
        box.append(add);
      }
    } else if (p.kind === 'file') {
      const sel = document.createElement('select');
      sel.setAttribute('aria-label', p.name);
      for (const f of state.files) sel.add(new Option(f, f));
      sel.value = table[p.name];
      sel.onchange = () => {
        table[p.name] = sel.value;
        commit(true);
      };
      box.append(row(p.name, title, sel, document.createElement('span')));
    }
  }
}

function wrap(...els) {
  const s = document.createElement('span');
  s.append(...els);
  return s;
}

// ---- Views ----

function refresh() {
  clearTimeout(refreshTimer);
  refreshTimer = setTimeout(() => {
    refreshTimer = null;
    refreshNow().catch((e) => status(`a view failed: ${e.message}`));
  }, 0);
}

let refreshCount = 0;

async function refreshNow() {
  inflight++;
  try {
    await refreshViews();
  } finally {
    inflight--;
  }
}

async function refreshViews() {
  const n = ++refreshCount;
  const t0 = performance.now();
  const v = state.view;
  $('incidence').textContent = `theta_i ${v.theta_i.toFixed(1)}, phi_i ${v.phi_i.toFixed(1)} degrees`;
  await Promise.all([refreshPolar(), refreshAlbedo(), refreshLobe(), refreshSlice(), refreshLit()]);
  const notes = lit.errors && lit.errors.length ? `; ${lit.errors.join('; ')}` : '';
  if (n === refreshCount) status(`views updated in ${(performance.now() - t0).toFixed(0)} ms${notes}`);
}

// wi in the plane phi_i; wo from -90 to 90 degrees in that plane (positive angles on the mirror
// side) and in the plane across it (phi_i + 90 degrees).
function polarDirs() {
  const v = state.view;
  const wi = spherical(v.theta_i * deg, v.phi_i * deg);
  const wo = [];
  for (const plane of [v.phi_i + 180, v.phi_i + 90]) {
    for (let k = 0; k < POLAR_STEPS; k++) {
      const t = (-90 + (180 * k) / (POLAR_STEPS - 1)) * deg;
      const d = spherical(Math.abs(t), (plane + (t < 0 ? 180 : 0)) * deg);
      wo.push(...d);
    }
  }
  return { wi, wo };
}

async function refreshPolar() {
  const { wi, wo } = polarDirs();
  const answers = await Promise.all(state.slots.map((s) => api('eval', { material: s.material, wi, wo })));
  state.polar = answers.map((a) => ({ wi, wo, f: a.f }));
  drawPolar();
}

function drawPolar() {
  const c = $('polar');
  const g = c.getContext('2d');
  g.clearRect(0, 0, c.width, c.height);
  const R = 140;
  const centres = [[165, 175], [475, 175]];
  let max = 0;
  for (const d of state.polar) for (let k = 0; k < 2 * POLAR_STEPS; k++) max = Math.max(max, lum(d.f, k));
  const radius = (x) => {
    if (!(max > 0)) return 0;
    if (!state.view.log) return x / max;
    return x > 0 ? Math.max(0, 1 + Math.log10(x / max) / DECADES) : 0;
  };
  g.font = '12px system-ui, sans-serif';
  g.fillStyle = '#5b6570';
  centres.forEach(([cx, cy], plane) => {
    g.strokeStyle = '#d4d9de';
    for (const r of [0.25, 0.5, 0.75, 1]) {
      g.beginPath();
      g.arc(cx, cy, r * R, Math.PI, 2 * Math.PI);
      g.stroke();
    }
    g.beginPath();
    g.moveTo(cx - R, cy);
    g.lineTo(cx + R, cy);
    g.moveTo(cx, cy);
    g.lineTo(cx, cy - R);
    g.stroke();
    g.fillText(plane === 0 ? 'in the plane of incidence' : 'across the plane of incidence', cx - R, cy + 22);
    if (plane === 0) {
      const t = -state.view.theta_i * deg;
      g.strokeStyle = '#b3261e';
      g.beginPath();
      g.moveTo(cx, cy);
      g.lineTo(cx + R * Math.sin(t), cy - R * Math.cos(t));
      g.stroke();
    }
    state.polar.forEach((d, i) => {
      g.strokeStyle = SLOT_COLOURS[i];
      g.lineWidth = i === state.active ? 2 : 1.2;
      g.beginPath();
      for (let k = 0; k < POLAR_STEPS; k++) {
        const t = (-90 + (180 * k) / (POLAR_STEPS - 1)) * deg;
        const r = radius(lum(d.f, plane * POLAR_STEPS + k)) * R;
        const x = cx + r * Math.sin(t), y = cy - r * Math.cos(t);
        if (k === 0) g.moveTo(x, y);
        else g.lineTo(x, y);
      }
      g.stroke();
      g.lineWidth = 1;
    });
  });
  g.fillText(state.view.log ? `log: ${DECADES} decades below ${max.toPrecision(3)}` : `linear: outer ring ${max.toPrecision(3)} per sr`, 10, 16);
}

async function refreshAlbedo() {
  const answers = await Promise.all(
    state.slots.map((s) => api('albedo', { material: s.material, theta_o: ALBEDO_ANGLES, phi_o: state.view.phi_i, samples: ALBEDO_SAMPLES })),
  );
  state.albedo = answers;
  drawAlbedo();
}

function drawAlbedo() {
  const c = $('albedo');
  const g = c.getContext('2d');
  g.clearRect(0, 0, c.width, c.height);
  const L = 48, B = 36, W = c.width - L - 12, H = c.height - B - 12;
  const l3 = (v) => LUM[0] * v[0] + LUM[1] * v[1] + LUM[2] * v[2];
  let top = 1;
  for (const a of state.albedo) for (const m of a.mean) top = Math.max(top, l3(m));
  const x = (t) => L + (t / 90) * W, y = (e) => 12 + H - (e / top) * H;
  g.strokeStyle = '#d4d9de';
  g.fillStyle = '#5b6570';
  g.font = '12px system-ui, sans-serif';
  for (let t = 0; t <= 90; t += 15) {
    g.beginPath();
    g.moveTo(x(t), y(0));
    g.lineTo(x(t), y(top));
    g.stroke();
    g.fillText(String(t), x(t) - 6, y(0) + 14);
  }
  for (let e = 0; e <= top + 1e-9; e += top > 1.5 ? 0.5 : 0.25) {
    g.beginPath();
    g.moveTo(x(0), y(e));
    g.lineTo(x(90), y(e));
    g.stroke();
    g.fillText(e.toFixed(2), 8, y(e) + 4);
  }
  g.fillText('theta_o (degrees)', L + W / 2 - 40, c.height - 4);
  state.albedo.forEach((a, i) => {
    // The band: luminance of the mean plus and minus two luminance-weighted standard errors, a
    // bound on two standard errors of the luminance itself.
    g.fillStyle = SLOT_COLOURS[i] + '33';
    g.beginPath();
    a.theta_o.forEach((t, k) => g.lineTo(x(t), y(l3(a.mean[k]) + 2 * l3(a.stderr[k]))));
    for (let k = a.theta_o.length - 1; k >= 0; k--) g.lineTo(x(a.theta_o[k]), y(l3(a.mean[k]) - 2 * l3(a.stderr[k])));
    g.fill();
    g.strokeStyle = SLOT_COLOURS[i];
    g.beginPath();
    a.theta_o.forEach((t, k) => g.lineTo(x(t), y(l3(a.mean[k]))));
    g.stroke();
  });
}

async function refreshSlice() {
  const slot = state.slots[state.active];
  const a = await api('eval', { material: slot.material, half_diff: { size: [SLICE_SIZE, SLICE_SIZE], phi_h: state.view.phi_i, phi_d: 90 } });
  state.slice = a;
  const c = $('slice');
  const g = c.getContext('2d');
  const img = g.createImageData(SLICE_SIZE, SLICE_SIZE);
  const n = SLICE_SIZE * SLICE_SIZE;
  const l = Float64Array.from({ length: n }, (_, k) => lum(a.f, k));
  const sorted = Array.from(l).filter((x) => x > 0).sort((p, q) => p - q);
  // The 99.5th percentile tops the scale, as in `lobes plot`: grazing 1/cos growth would
  // otherwise leave the slice in one colour.
  const top = sorted.length ? sorted[Math.min(sorted.length - 1, Math.floor(sorted.length * 0.995))] : 1;
  for (let j = 0; j < SLICE_SIZE; j++) {
    for (let k = 0; k < SLICE_SIZE; k++) {
      const v = l[j * SLICE_SIZE + k];
      const s = v > 0 ? Math.min(1, Math.max(0, 1 + Math.log10(v / top) / DECADES)) : 0;
      // theta_d grows upward: image row 0 is the largest theta_d.
      const p = 4 * ((SLICE_SIZE - 1 - j) * SLICE_SIZE + k);
      const [r, gg, b] = ramp(s);
      img.data[p] = r;
      img.data[p + 1] = gg;
      img.data[p + 2] = b;
      img.data[p + 3] = 255;
    }
  }
  const tmp = new OffscreenCanvas(SLICE_SIZE, SLICE_SIZE);
  tmp.getContext('2d').putImageData(img, 0, 0);
  g.imageSmoothingEnabled = false;
  g.drawImage(tmp, 0, 0, c.width, c.height);
}

// A dark-to-bright colour ramp (black, purple, orange, pale yellow).
function ramp(s) {
  const stops = [[0, 0, 4], [120, 28, 109], [237, 105, 37], [252, 255, 164]];
  const x = s * (stops.length - 1);
  const i = Math.min(stops.length - 2, Math.floor(x));
  const t = x - i;
  return stops[i].map((a, c) => a + (stops[i + 1][c] - a) * t);
}

// ---- WebGL 2 helpers ----

function compile(gl, type, source) {
  const s = gl.createShader(type);
  gl.shaderSource(s, source);
  gl.compileShader(s);
  if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) {
    const log = gl.getShaderInfoLog(s);
    gl.deleteShader(s);
    throw new Error(log || 'the shader did not compile');
  }
  return s;
}

function program(gl, vs, fs) {
  const p = gl.createProgram();
  gl.attachShader(p, compile(gl, gl.VERTEX_SHADER, vs));
  gl.attachShader(p, compile(gl, gl.FRAGMENT_SHADER, fs));
  gl.linkProgram(p);
  if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p) || 'the program did not link');
  return p;
}

const sub = (a, b) => a.map((x, i) => x - b[i]);
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const normalise = (a) => {
  const l = Math.hypot(...a);
  return a.map((x) => x / l);
};

// Column-major 4x4 matrices.
function perspective(fovDeg, aspect, near, far) {
  const f = 1 / Math.tan((fovDeg * deg) / 2);
  return [f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / (near - far), -1, 0, 0, (2 * far * near) / (near - far), 0];
}

function lookAt(eye, at, up) {
  const z = normalise(sub(eye, at));
  const x = normalise(cross(up, z));
  const y = cross(z, x);
  return [x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0, -dot(x, eye), -dot(y, eye), -dot(z, eye), 1];
}

function multiply(a, b) {
  const o = new Array(16).fill(0);
  for (let c = 0; c < 4; c++) for (let r = 0; r < 4; r++) for (let k = 0; k < 4; k++) o[c * 4 + r] += a[k * 4 + r] * b[c * 4 + k];
  return o;
}


// ---- The lit view ----

// The lit view's geometry, after the library: the camera ray through a point of the viewport (as
// `lobes render` shoots them, through the same camera), intersected with the object analytically.
// The object is LIT_OBJECT, which litProgram defines before this (a program per object: chosen
// by a uniform, the if-chain cost SwiftShader 3.5 ms a frame at 512 x 512): 0, the unit sphere
// at the origin with the uv tangent (along the parallels about +z, the axis toward the camera);
// 1, the unit disc through the origin with normal u_disc_normal and concentric tangents; 2,
// nothing (the background behind a mesh). The tangent is turned about the normal by the angle whose cosine and
// sine are u_rotation_cs (computed once per draw rather than per pixel).
const LIT_GEOMETRY = `
out vec4 frag_color;
uniform vec2 u_viewport_origin;
uniform vec2 u_viewport_size;
uniform vec3 u_camera_right;
uniform vec3 u_camera_up;
uniform vec3 u_camera_forward;
uniform vec3 u_disc_normal;
uniform vec2 u_rotation_cs;
// The shading frame of unit normal n and a tangent t perpendicular to it (both objects give
// such a pair, so the Gram-Schmidt step of lobes_shade has nothing to do), t turned by the
// rotation; the frame of n alone where t is zero (the sphere's poles, the disc's centre), as
// lobes render falls back.
LobesFrame lit_frame(vec3 n, vec3 t) {
  float tl = lobes_length(t);
  if (!(tl > 0.0)) return lobes_frame_from_normal(n);
  vec3 tu = t * (1.0 / tl);
  vec3 tr = u_rotation_cs.x * tu + u_rotation_cs.y * cross(n, tu);
  return LobesFrame(tr, cross(n, tr), n);
}
// The camera ray through film point xy (pixels): its direction, and whether it hits the object
// (then p and the shading frame).
bool lit_hit(vec2 xy, out vec3 d, out vec3 p, out LobesFrame frame) {
  vec2 ndc = 2.0 * (xy - u_viewport_origin) / u_viewport_size - 1.0;
  vec3 o = camera_position;
  d = normalize(u_camera_forward + ndc.x * u_camera_right + ndc.y * u_camera_up);
  p = vec3(0.0);
  frame = LobesFrame(vec3(1.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0), vec3(0.0, 0.0, 1.0));
#if LIT_OBJECT == 0
  float b = dot(o, d);
  float disc = b * b - (dot(o, o) - 1.0);
  if (disc < 0.0) return false;
  float s = -b - sqrt(disc);
  if (s <= 0.0) return false;
  p = o + s * d;
  frame = lit_frame(normalize(p), vec3(-p.y, p.x, 0.0));
  return true;
#elif LIT_OBJECT == 1
  float dn = dot(d, u_disc_normal);
  float s = -dot(o, u_disc_normal) / dn;
  p = o + s * d;
  if (!(s > 0.0) || dot(p, p) > 1.0) return false;
  // The side facing the camera.
  frame = lit_frame(dn < 0.0 ? u_disc_normal : -u_disc_normal, cross(u_disc_normal, p));
  return true;
#else
  return false;
#endif
}
`;

// The analytic objects are drawn as a polygon around their outline, not as a full-screen
// triangle: SwiftShader runs every instruction of a fragment shader on every pixel it covers
// (it executes both sides of a branch, masked), so a pixel the object misses costs as much as one
// it hits, and only pixels outside every triangle cost nothing. The polygon circumscribes the
// object's rim circle in that circle's plane (the sphere's circle of tangency as seen from the
// camera; the disc's edge), RIM_MARGIN wider, and is projected through the camera: the
// projection of a planar convex set holding the rim holds the outline, and the margin keeps the
// studio view's jittered rays (up to half a pixel from the centre) inside it. Pixels outside it
// are the miss colour: black for the point light (the clear colour), the environment in the
// studio (the object 'none' program drawn full-screen first). Under the point light the sphere's
// polygon also leaves out the part the light does not reach (objectCorners), which is black.
const RIM_SIDES = 32;
const RIM_MARGIN = 1.02;
// Most corners of an object's polygon: the rim's and the terminator's.
const MAX_CORNERS = 2 * RIM_SIDES;
const OBJECT_VS = `#version 300 es
uniform vec3 camera_position;
uniform vec3 u_camera_right;
uniform vec3 u_camera_up;
uniform vec3 u_camera_forward;
// The polygon's corners in world space, in order around it (convex as the camera sees it).
uniform vec3 u_corners[${MAX_CORNERS}];
void main() {
  // Triangle k of the fan from corner 0: corners 0, k + 1 and k + 2.
  int k = gl_VertexID / 3, corner = gl_VertexID - 3 * k;
  vec3 p = u_corners[corner == 0 ? 0 : k + corner];
  // The inverse of lit_hit's ray d = forward + ndc.x right + ndc.y up (right, up perpendicular to
  // forward), with the depth along forward as w.
  vec3 d = p - camera_position;
  gl_Position = vec4(dot(d, u_camera_right) / dot(u_camera_right, u_camera_right),
    dot(d, u_camera_up) / dot(u_camera_up, u_camera_up), 0.0, dot(d, u_camera_forward));
}`;

// The RIM_SIDES corners of the polygon circumscribing a circle (centre c, unit perpendicular
// axes u and v in its plane, radius r), RIM_MARGIN wider; corner k at angle 2 pi k / RIM_SIDES.
function circumscribed(c, u, v, r) {
  const k = (RIM_MARGIN * r) / Math.cos(Math.PI / RIM_SIDES);
  return Array.from({ length: RIM_SIDES }, (_, i) => {
    const a = (2 * Math.PI * i) / RIM_SIDES;
    return c.map((x, j) => x + k * (Math.cos(a) * u[j] + Math.sin(a) * v[j]));
  });
}

// The rim circle of an analytic object (centre, unit axes u and v, radius).
function rimCircle(object, right, up) {
  if (object === 'disc') {
    const n = DISC_NORMAL;
    const u = normalise(cross(n, [0, 1, 0]));
    return { c: [0, 0, 0], u, v: cross(n, u), r: 1 };
  }
  // The unit sphere seen from distance L touches its cone of sight on the circle at 1/L from its
  // centre toward the camera, of radius sqrt(1 - 1/L^2).
  const l = Math.hypot(...CAMERA);
  return { c: CAMERA.map((x) => x / (l * l)), u: right, v: up, r: Math.sqrt(1 - 1 / (l * l)) };
}

// The corners of an object's polygon: the rim's, or for the sphere under the point light at
// `light`, those of the lit part. The light reaches the points p of the unit sphere with
// p.light > 1: the cap K of the ball cut off by the terminator's plane. The projection of the
// convex K holds every lit pixel; its outline is the projection of the terminator circle and of
// the arc of the rim inside K, so the convex hull of the terminator's circumscribed polygon and of
// the rim polygon's corners beside that arc holds it (each in its circle's plane, as for the rim).
function objectCorners(object, right, up, light) {
  const rim = rimCircle(object, right, up);
  const corners = circumscribed(rim.c, rim.u, rim.v, rim.r);
  if (object !== 'sphere' || !light) return corners;
  const l2 = dot(light, light);
  const axis = normalise(light);
  const u = normalise(cross(axis, Math.abs(axis[1]) < 0.9 ? [0, 1, 0] : [1, 0, 0]));
  const terminator = circumscribed(light.map((x) => x / l2), u, cross(axis, u), Math.sqrt(1 - 1 / l2));
  // p(a).light along the rim, p(a) = c + r (cos a u + sin a v), is b + A cos(a - phi): its largest
  // value over the sector between corners k and k + 1 decides whether the arc enters K there.
  const b = dot(rim.c, light);
  const cu = rim.r * dot(rim.u, light), cv = rim.r * dot(rim.v, light);
  const phi = Math.atan2(cv, cu), amp = Math.hypot(cu, cv);
  const at = (a) => b + amp * Math.cos(a - phi);
  const step = (2 * Math.PI) / RIM_SIDES;
  const keep = new Array(RIM_SIDES).fill(false);
  for (let k = 0; k < RIM_SIDES; k++) {
    const a0 = k * step, a1 = a0 + step;
    const inside = (((phi - a0) % (2 * Math.PI)) + 2 * Math.PI) % (2 * Math.PI) <= step;
    const peak = inside ? b + amp : Math.max(at(a0), at(a1));
    if (peak >= 1) keep[k] = keep[(k + 1) % RIM_SIDES] = true;
  }
  return hull([...terminator, ...corners.filter((_, k) => keep[k])], right, up);
}

// The convex hull of world-space points as the camera sees them (Andrew's monotone chain over
// their projections), in order around it.
function hull(points, right, up) {
  const forward = normalise(sub([0, 0, 0], CAMERA));
  const flat = points.map((p) => {
    const d = sub(p, CAMERA);
    const w = dot(d, forward);
    return { p, x: dot(d, right) / w, y: dot(d, up) / w };
  });
  flat.sort((a, b) => a.x - b.x || a.y - b.y);
  const turn = (o, a, b) => (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
  const chain = (list) => {
    const out = [];
    for (const q of list) {
      while (out.length >= 2 && turn(out[out.length - 2], out[out.length - 1], q) <= 0) out.pop();
      out.push(q);
    }
    out.pop();
    return out;
  };
  return [...chain(flat), ...chain([...flat].reverse())].map((q) => q.p);
}

// A shipped mesh, rasterised: the vertex shader places its corners (already in the unit ball,
// world space) through the lit view's camera, shifted by u_jitter (pixels) for the studio view's
// box filter; the fragment's hit is the interpolated corner data, as a ray hit's barycentric
// blend in `lobes render`.
const MESH_VS = `#version 300 es
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec3 a_tangent;
uniform mat4 u_view_proj;
uniform vec2 u_jitter_ndc;
out vec3 v_position;
out vec3 v_normal;
out vec3 v_tangent;
void main() {
  v_position = a_position;
  v_normal = a_normal;
  v_tangent = a_tangent;
  vec4 c = u_view_proj * vec4(a_position, 1.0);
  gl_Position = vec4(c.xy + u_jitter_ndc * c.w, c.zw);
}`;
const MESH_GEOMETRY = `
out vec4 frag_color;
in vec3 v_position;
in vec3 v_normal;
in vec3 v_tangent;
uniform vec2 u_rotation_cs;
bool lit_hit(vec2 xy, out vec3 d, out vec3 p, out LobesFrame frame) {
  p = v_position;
  d = normalize(p - camera_position);
  vec3 n = normalize(v_normal);
  vec3 t = v_tangent;
  t = u_rotation_cs.x * t + u_rotation_cs.y * cross(n, t);
  frame = lobes_frame_from_normal_tangent_or_fallback(n, t);
  return true;
}
`;

// Linear radiance to the screen's sRGB, clamped to [0, 1] (the show pass and the point light's
// main). Above the linear segment 1.055 c^(1/2.4) - 0.055 is a fit in c, c^(1/2), c^(1/4) and
// c^(1/8), this project's (least maximum error on [0.0031308, 1], iteratively reweighted least
// squares: 4.4e-5, a hundredth of an 8-bit level): three square roots per channel, where pow
// costs SwiftShader a logarithm and an exponential (point light, 12 alternating runs of each
// form: 7.5% more frames per second for both fur presets, 9% for white_lambert).
const SRGB = `
vec3 srgb(vec3 c) {
  c = clamp(c, 0.0, 1.0);
  vec3 s1 = sqrt(c);
  vec3 s2 = sqrt(s1);
  vec3 s3 = sqrt(s2);
  vec3 curve = -0.01756499 * c + 0.64237154 * s1 + 0.71210355 * s2 - 0.336867 * s3;
  return mix(12.92 * c, curve, step(0.0031308, c));
}
`;

// Point light: one ray per pixel centre shaded by `lobes_shade_in_frame`; misses are black. Drawn
// straight to the screen (u_encode: times u_scale = 2^exposure, as sRGB), or as linear radiance
// into a float target for readLinear (alpha 1: one sample). The screen path skips the float
// target and the show pass.
const LIT_MAIN = SRGB + `
uniform bool u_encode;
uniform float u_scale;
void main() {
  vec3 d, p;
  LobesFrame frame;
  vec3 l = lit_hit(gl_FragCoord.xy, d, p, frame) ? lobes_shade_in_frame(p, frame) : vec3(0.0);
  frag_color = vec4(u_encode ? srgb(l * u_scale) : l, 1.0);
}
`;

// The studio environment's accessors for shaders/environment.glsl (glsl::ENVIRONMENT, from
// /api/environment), over the textures of /api/environment/tables.
const envAccessors = (e) => `
const uint ENV_W = ${e.width}u;
const uint ENV_H = ${e.height}u;
const float ENV_COS = ${Math.cos(e.rotation_deg * deg).toPrecision(9)};
const float ENV_SIN = ${Math.sin(e.rotation_deg * deg).toPrecision(9)};
const float ENV_SCALE = ${e.scale.toPrecision(9)};
uniform highp sampler2D u_env_texels;
uniform highp sampler2D u_env_rows;
uniform highp sampler2D u_env_patches;
vec4 env_texel(uint x, uint y) { return texelFetch(u_env_texels, ivec2(x, y), 0); }
vec2 env_row_alias(uint y) { return texelFetch(u_env_rows, ivec2(y, 0), 0).xy; }
vec2 env_patch_alias(uint x, uint y) { return texelFetch(u_env_patches, ivec2(x, y), 0).xy; }
`;

// Studio environment, one sample per pixel per pass added to the previous passes' sum (u_accum;
// alpha counts the samples): a camera ray through a uniform point of the pixel (the box filter of
// `lobes render`), and at its hit the direct light of the environment by both strategies, one
// environment sample and one material sample, weighted by the power heuristic: the estimator of
// `lobes render` with integrator = "direct". Misses see the environment. There are no shadow
// rays: the sphere, the disc and the pillow are convex; the blob and the knot are not, and the
// view leaves out their shadows on themselves (the point light's view too).
const IBL_MAIN = `
uniform highp sampler2D u_accum;
uniform uint u_pass;
// The first sample of a sum (the preview's only one): nothing to add to.
uniform bool u_first;
void main() {
  ivec2 px = ivec2(gl_FragCoord.xy);
  uint state = lobes_pcg_hash(lobes_pcg_hash(u_pass) ^ uint(px.y * 8192 + px.x));
  vec2 jitter = vec2(lobes_uniform(state), lobes_uniform(state));
  vec3 d, p;
  LobesFrame frame;
  vec3 l = vec3(0.0);
  if (!lit_hit(vec2(px) + jitter, d, p, frame)) {
    l = env_eval_pdf(d).xyz;
  } else {
    vec3 wo = lobes_to_local(frame, -d);
    vec3 wi_w;
    vec4 e = env_sample(vec2(lobes_uniform(state), lobes_uniform(state)), wi_w);
    vec3 wi = lobes_to_local(frame, wi_w);
    // The material's sample and its density at the environment's direction from one setup (the
    // Lafortune and fake fur mixtures: 1.6x and 1.5x the passes per second of the two calls).
    float pdf_wi;
    LobesSample b = lobes_material_sample_pdf(wo, vec3(lobes_uniform(state), lobes_uniform(state), lobes_uniform(state)), wi, pdf_wi);
    if (e.w > 0.0 && wi.z > LOBES_MIN_COS) {
      vec3 f = lobes_material_eval(wi, wo);
      if (f != vec3(0.0)) {
        l += f * e.xyz * (wi.z * power_heuristic(e.w, pdf_wi) / e.w);
      }
    }
    if (b.valid) {
      vec4 h = env_eval_pdf(lobes_to_world(frame, b.wi));
      l += b.weight * h.xyz * power_heuristic(b.pdf, h.w);
    }
  }
  // A sample that is not a finite number is dropped (counted as no sample), as lobes render
  // drops and counts them.
  bool bad = any(isnan(l)) || any(isinf(l));
  frag_color = (u_first ? vec4(0.0) : texelFetch(u_accum, px, 0)) + (bad ? vec4(0.0) : vec4(l, 1.0));
}
`;

// Linear radiance (the mean of the samples) times 2^exposure, encoded as sRGB for the screen.
const SHOW_VS = `#version 300 es
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(2.0 * p - 1.0, 0.0, 1.0);
}`;
const SHOW_FS = `#version 300 es
precision highp float;
uniform sampler2D u_image;
uniform float u_scale;
// 1, or PREVIEW_SHRINK for the preview (each of its pixels covers that many screen pixels a side).
uniform int u_shrink;
out vec4 colour;
${SRGB}
void main() {
  // The sum of the samples over their count (alpha).
  vec4 sum = texelFetch(u_image, ivec2(gl_FragCoord.xy) / u_shrink, 0);
  colour = vec4(srgb(sum.rgb / max(sum.a, 1.0) * u_scale), 1.0);
}`;

// Most samples per pixel the studio view accumulates before it stops (its noise is then below
// what 8-bit sRGB shows for all but the brightest highlights).
const IBL_MAX_SAMPLES = 1024;

// After a change the studio view first shows a preview: one sample per pixel at 1 / PREVIEW_SHRINK
// of the resolution each way (a sixteenth of a pass's work: 70 to 110 ms for fake fur on
// SwiftShader, where a full pass takes a second), drawn at once. The full-resolution passes start once nothing
// has changed for REFINE_DELAY_MS, so that a slider dragged over a slow material is answered at
// the preview's rate rather than queued behind full passes.
const PREVIEW_SHRINK = 4;
const REFINE_DELAY_MS = 150;

const lit = { gl: null, programs: new Map(), targets: [], preview: null, current: 0, show: null, frames: 0, env: null, samples: 0, timer: 0, refine: 0, meshes: new Map() };

// A float texture for the float data of the view or the environment's tables (float textures
// are not filterable in WebGL 2: with a filtering sampler it would be incomplete and read black).
function floatTexture(gl, format, width, height, data) {
  const tex = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, tex);
  gl.texStorage2D(gl.TEXTURE_2D, 1, format, width, height);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  if (data) gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, width, height, format === gl.RGBA32F ? gl.RGBA : gl.RG, gl.FLOAT, data);
  return tex;
}

function initLit() {
  const c = $('lit');
  const gl = c.getContext('webgl2', { antialias: false, preserveDrawingBuffer: true });
  if (!gl) throw new Error('this browser has no WebGL 2');
  if (!gl.getExtension('EXT_color_buffer_float')) throw new Error('this browser cannot render to float textures (EXT_color_buffer_float)');
  lit.gl = gl;
  lit.vao = gl.createVertexArray();
  // Two float targets, sums of linear radiance (alpha: the sample count): the studio view adds
  // a pass to the previous one's target in the other; the show pass exposes and encodes.
  const target = (w, h) => {
    const tex = floatTexture(gl, gl.RGBA32F, w, h);
    const fb = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, tex, 0);
    // Depth for the meshes.
    const depth = gl.createRenderbuffer();
    gl.bindRenderbuffer(gl.RENDERBUFFER, depth);
    gl.renderbufferStorage(gl.RENDERBUFFER, gl.DEPTH_COMPONENT24, w, h);
    gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, depth);
    return { tex, fb };
  };
  lit.targets = [0, 1].map(() => target(c.width, c.height));
  lit.preview = target(c.width / PREVIEW_SHRINK, c.height / PREVIEW_SHRINK);
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  lit.show = program(gl, SHOW_VS, SHOW_FS);
  let dragging = false;
  const move = (e) => {
    const r = c.getBoundingClientRect();
    const x = (2 * (e.clientX - r.left)) / r.width - 1, y = 1 - (2 * (e.clientY - r.top)) / r.height;
    const s = x * x + y * y;
    state.view.light = s < 1 ? [x, y, Math.sqrt(1 - s)] : [x / Math.sqrt(s), y / Math.sqrt(s), 0];
    drawLit();
    saveUrl();
  };
  c.onpointerdown = (e) => {
    if (state.view.lighting !== 'point') return;
    dragging = true;
    c.setPointerCapture(e.pointerId);
    move(e);
  };
  c.onpointermove = (e) => dragging && move(e);
  c.onpointerup = () => (dragging = false);
}

// The studio environment: its description and GLSL from /api/environment, its tables from
// /api/environment/tables as three textures (texel records; row alias entries; patch alias
// entries).
async function loadEnvironment() {
  const e = await api('environment');
  const r = await fetch('/api/environment/tables');
  if (!r.ok) throw new Error(`the environment's tables did not load (HTTP ${r.status})`);
  const data = new Float32Array(await r.arrayBuffer());
  const { width: w, height: h } = e;
  const texels = w * h * 4, rows = (h - 1) * 2;
  if (data.length !== texels + rows + w * (h - 1) * 2) throw new Error(`the environment's tables hold ${data.length} numbers`);
  const gl = lit.gl;
  lit.env = {
    info: e,
    source: envAccessors(e) + e.glsl,
    texels: floatTexture(gl, gl.RGBA32F, w, h, data.subarray(0, texels)),
    rows: floatTexture(gl, gl.RG32F, h - 1, 1, data.subarray(texels, texels + rows)),
    patches: floatTexture(gl, gl.RG32F, w, h - 1, data.subarray(texels + rows)),
  };
}

// The disc's normal: turned 60 degrees about x, toward the camera's top.
const DISC_NORMAL = [0, Math.sin(60 * deg), Math.cos(60 * deg)];

// The analytic objects' LIT_OBJECT values (LIT_GEOMETRY).
const OBJECT_IDS = { sphere: 0, disc: 1, none: 2 };

// The program for a material's fragment library under the lighting's main, for an analytic
// object (sphere, disc or none) or a mesh (any other name), compiled once.
function litProgram(library, lighting, object) {
  const mesh = !(object in OBJECT_IDS);
  const key = `${lighting} ${mesh ? 'mesh' : object}\n${library}`;
  let p = lit.programs.get(key);
  if (!p) {
    const studio = lighting === 'studio';
    const geometry = mesh ? MESH_GEOMETRY : `#define LIT_OBJECT ${OBJECT_IDS[object]}\n${LIT_GEOMETRY}`;
    const fs = library + (studio ? lit.env.source : '') + geometry + (studio ? IBL_MAIN : LIT_MAIN);
    p = program(lit.gl, mesh ? MESH_VS : object === 'none' ? SHOW_VS : OBJECT_VS, fs);
    lit.programs.set(key, p);
  }
  return p;
}

// The shipped meshes (/api/meshes), each loaded on first use into a vertex array of its
// triangles' corners (position, normal, tangent).
const isMesh = (object) => object !== 'sphere' && object !== 'disc';

async function loadMesh(name) {
  if (lit.meshes.has(name)) return;
  const r = await fetch(`/api/meshes/${encodeURIComponent(name)}`);
  if (!r.ok) throw new ApiError((await r.json()).error);
  const data = new Float32Array(await r.arrayBuffer());
  const gl = lit.gl;
  const vao = gl.createVertexArray();
  const buf = gl.createBuffer();
  gl.bindVertexArray(vao);
  gl.bindBuffer(gl.ARRAY_BUFFER, buf);
  gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
  for (let a = 0; a < 3; a++) {
    gl.enableVertexAttribArray(a);
    gl.vertexAttribPointer(a, 3, gl.FLOAT, false, 36, 12 * a);
  }
  gl.bindVertexArray(null);
  lit.meshes.set(name, { vao, count: data.length / 9 });
}

// The radical inverse of k in base b: the Halton points that jitter a mesh's passes.
function halton(k, b) {
  let f = 1, r = 0;
  for (let i = k + 1; i > 0; i = Math.floor(i / b)) {
    f /= b;
    r += f * (i % b);
  }
  return r;
}

async function refreshLit() {
  await Promise.all(
    state.slots.map(async (s) => {
      if (s.glslError) {
        s.glsl = null;
        return;
      }
      const key = JSON.stringify(s.material);
      if (s.glslKey !== key) {
        const g = await api('glsl', { material: s.material, target: 'gles300' });
        s.glsl = g;
        s.glslKey = key;
      }
    }),
  );
  drawLit();
}

// The viewports of the compared materials, side by side (two) or in a 2 x 2 grid.
function viewports(n, w, h) {
  if (n === 1) return [[0, 0, w, h]];
  if (n === 2) return [[0, 0, w / 2, h], [w / 2, 0, w / 2, h]];
  return [[0, h / 2, w / 2, h / 2], [w / 2, h / 2, w / 2, h / 2], [0, 0, w / 2, h / 2], [w / 2, 0, w / 2, h / 2]].slice(0, n);
}

// Fits the chosen model to the active material (POST /api/fit, `lobes fit` with its defaults) and
// adds the fit as a compared material: the plots overlay data and fit, the lit view draws the
// fit (measured data has no GLSL form).
async function fitActive() {
  if (state.slots.length >= MAX_SLOTS) throw new Error(`at most ${MAX_SLOTS} materials are compared: remove one to make room for the fit`);
  const model = $('fit-model').value;
  const body = { data: state.slots[state.active].material, model, loss: $('fit-loss').value };
  if (model === 'lafortune') body.lobes = Number($('fit-lobes').value);
  status(`fitting ${model} ...`);
  inflight++;
  try {
    const r = await api('fit', body);
    const i = state.slots.length;
    await setMaterial(i, r.material);
    $('fit-result').textContent = r.header.join('\n');
    showError(null);
    buildPanel();
    saveUrl();
    refresh();
  } finally {
    inflight--;
  }
}

// Loads the chosen object's mesh if it is one, then draws.
async function showObject() {
  inflight++;
  try {
    if (isMesh(state.view.object)) await loadMesh(state.view.object);
  } finally {
    inflight--;
  }
  drawLit();
}

// Draws the view anew: the point light's image, or the studio's preview (its full passes follow
// on animation frames once the view has stayed unchanged for REFINE_DELAY_MS, `progress`).
function drawLit() {
  lit.samples = 0;
  cancelAnimationFrame(lit.timer);
  clearTimeout(lit.refine);
  lit.timer = lit.refine = 0;
  if (state.view.lighting !== 'studio') {
    pass();
    return;
  }
  pass(false, true);
  lit.refine = setTimeout(() => {
    lit.refine = 0;
    lit.timer = requestAnimationFrame(progress);
  }, REFINE_DELAY_MS);
}

// One more studio pass per animation frame until IBL_MAX_SAMPLES.
function progress() {
  lit.timer = 0;
  if (state.view.lighting !== 'studio' || lit.samples >= IBL_MAX_SAMPLES) return;
  pass();
  lit.timer = requestAnimationFrame(progress);
}

// `n` studio passes now (the tests' and the benchmark's way to converge without waiting on
// animation frames).
function accumulate(n) {
  clearTimeout(lit.refine);
  lit.refine = 0;
  for (let i = 0; i < n && lit.samples < IBL_MAX_SAMPLES; i++) pass();
  return lit.samples;
}

// One pass: every viewport's material drawn straight to the screen (point light), or added to the
// last pass's sums into the other target (studio; the first pass after a change adds to nothing)
// and then shown; with `linear`, the point light's linear radiance into the current target
// instead of the screen (readLinear); with `preview`, the studio's first sample into the preview
// target at 1 / PREVIEW_SHRINK of the resolution, shown enlarged. A mesh is drawn over a
// background pass of the analytic program with no object (black, or the environment).
function pass(linear = false, preview = false) {
  const gl = lit.gl;
  const c = $('lit');
  const v = state.view;
  const studio = v.lighting === 'studio';
  const mesh = isMesh(v.object) ? lit.meshes.get(v.object) : null;
  if ((studio && !lit.env) || (isMesh(v.object) && !mesh)) return;
  const from = lit.targets[lit.current];
  if (studio && !preview) lit.current = 1 - lit.current;
  const to = preview ? lit.preview : lit.targets[lit.current];
  const shrink = preview ? PREVIEW_SHRINK : 1;
  const screen = !studio && !linear;
  gl.bindFramebuffer(gl.FRAMEBUFFER, screen ? null : to.fb);
  gl.viewport(0, 0, c.width / shrink, c.height / shrink);
  gl.clearColor(0, 0, 0, studio ? 0 : 1);
  gl.clearDepth(1);
  gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
  const light = v.light.map((x) => x * LIGHT_DISTANCE);
  // The camera's basis (scenes/bench-sphere.toml's camera: +y up, looking at the origin).
  const forward = normalise(sub([0, 0, 0], CAMERA));
  const right = normalise(cross(forward, [0, 1, 0]));
  const up = cross(right, forward);
  const view = lookAt(CAMERA, [0, 0, 0], [0, 1, 0]);
  // The pass's sub-pixel offset for a mesh: a Halton point (the pixel centre for the point light).
  const jitter = studio ? [halton(lit.samples, 2) - 0.5, halton(lit.samples, 3) - 0.5] : [0, 0];
  const errors = [];
  viewports(state.slots.length, c.width / shrink, c.height / shrink).forEach(([x, y, w, h], i) => {
    const s = state.slots[i];
    if (s.glslError) errors.push(`material ${i + 1} is not drawn: ${s.glslError}`);
    if (!s.glsl) return;
    let programs;
    try {
      const lib = s.glsl.library_fast;
      // What lies behind the object first (full-screen: the environment, for a mesh or the studio;
      // the point light's misses are the clear colour), then the object over it.
      const behind = (mesh || studio) && v.object !== 'none';
      programs = behind ? [litProgram(lib, v.lighting, 'none'), litProgram(lib, v.lighting, v.object)] : [litProgram(lib, v.lighting, v.object)];
    } catch (e) {
      errors.push(`material ${i + 1}: ${e.message}`);
      return;
    }
    gl.viewport(x, y, w, h);
    // 30 degrees across the width of the viewport.
    const tx = Math.tan((FOV_DEG * deg) / 2), ty = (tx * h) / w;
    programs.forEach((p, k) => {
      const background = k === 0 && programs.length === 2;
      const onMesh = mesh && !background;
      const polygon = !mesh && !background && v.object !== 'none';
      gl.useProgram(p);
      const set = (name, f, value) => gl[f](gl.getUniformLocation(p, name), value);
      set('u_viewport_origin', 'uniform2fv', [x, y]);
      set('u_viewport_size', 'uniform2fv', [w, h]);
      set('u_camera_right', 'uniform3fv', right.map((c) => c * tx));
      set('u_camera_up', 'uniform3fv', up.map((c) => c * ty));
      set('u_camera_forward', 'uniform3fv', forward);
      set('u_disc_normal', 'uniform3fv', DISC_NORMAL);
      set('u_rotation_cs', 'uniform2fv', [Math.cos(v.rotation * deg), Math.sin(v.rotation * deg)]);
      set('light_position', 'uniform3fv', light);
      set('light_intensity', 'uniform3fv', [LIGHT_INTENSITY, LIGHT_INTENSITY, LIGHT_INTENSITY]);
      set('camera_position', 'uniform3fv', CAMERA);
      if (onMesh) {
        gl.uniformMatrix4fv(gl.getUniformLocation(p, 'u_view_proj'), false, multiply(perspective((2 * Math.atan(ty)) / deg, w / h, 0.1, 20), view));
        set('u_jitter_ndc', 'uniform2fv', [(2 * jitter[0]) / w, (2 * jitter[1]) / h]);
      }
      for (const u of s.glsl.uniforms) {
        const loc = gl.getUniformLocation(p, u.name);
        if (u.type === 'int') gl.uniform1i(loc, Math.round(u.value[0]));
        else if (u.type === 'float') gl.uniform1f(loc, u.value[0]);
        else gl.uniform3fv(loc, u.value);
      }
      if (studio) {
        [from.tex, lit.env.texels, lit.env.rows, lit.env.patches].forEach((tex, unit) => {
          gl.activeTexture(gl.TEXTURE0 + unit);
          gl.bindTexture(gl.TEXTURE_2D, tex);
        });
        ['u_accum', 'u_env_texels', 'u_env_rows', 'u_env_patches'].forEach((name, unit) => set(name, 'uniform1i', unit));
        set('u_pass', 'uniform1ui', lit.samples);
        set('u_first', 'uniform1i', lit.samples === 0 ? 1 : 0);
      } else {
        set('u_encode', 'uniform1i', screen ? 1 : 0);
        set('u_scale', 'uniform1f', screen ? Math.pow(2, v.exposure) : 1);
      }
      if (onMesh) {
        gl.enable(gl.DEPTH_TEST);
        gl.enable(gl.CULL_FACE);
        gl.bindVertexArray(mesh.vao);
        gl.drawArrays(gl.TRIANGLES, 0, mesh.count);
        gl.disable(gl.CULL_FACE);
        gl.disable(gl.DEPTH_TEST);
      } else if (polygon) {
        const corners = objectCorners(v.object, right, up, studio ? null : light);
        set('u_corners', 'uniform3fv', corners.flat());
        gl.bindVertexArray(lit.vao);
        if (corners.length >= 3) gl.drawArrays(gl.TRIANGLES, 0, 3 * (corners.length - 2));
      } else {
        gl.bindVertexArray(lit.vao);
        gl.drawArrays(gl.TRIANGLES, 0, 3);
      }
    });
  });
  if (!preview) lit.samples = studio ? lit.samples + 1 : 1;
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  gl.viewport(0, 0, c.width, c.height);
  if (linear) return;
  if (studio) {
    gl.useProgram(lit.show);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, to.tex);
    gl.uniform1i(gl.getUniformLocation(lit.show, 'u_image'), 0);
    gl.uniform1f(gl.getUniformLocation(lit.show, 'u_scale'), Math.pow(2, v.exposure));
    gl.uniform1i(gl.getUniformLocation(lit.show, 'u_shrink'), shrink);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
  }
  lit.frames++;
  const count = `${lit.samples} sample${lit.samples === 1 ? '' : 's'} per pixel`;
  $('samples').textContent = !studio ? '' : preview ? `preview (1 sample per ${shrink} x ${shrink} pixels)` : count;
  if (errors.length) status(errors.join('; '));
  lit.errors = errors;
}

// The lit view's linear radiance (before exposure: the mean of its samples), rows bottom to top,
// RGBA with alpha the sample count.
// With `preview`, the studio's preview instead (1 / PREVIEW_SHRINK of the size each way).
function readLinear(preview = false) {
  const gl = lit.gl;
  const c = $('lit');
  // The point light's view is on the screen only: draw its linear radiance first.
  if (state.view.lighting !== 'studio') pass(true);
  const [w, h] = preview ? [c.width / PREVIEW_SHRINK, c.height / PREVIEW_SHRINK] : [c.width, c.height];
  const out = new Float32Array(w * h * 4);
  gl.bindFramebuffer(gl.FRAMEBUFFER, (preview ? lit.preview : lit.targets[lit.current]).fb);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.FLOAT, out);
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  for (let k = 0; k < out.length; k += 4) {
    const n = Math.max(out[k + 3], 1);
    for (let j = 0; j < 3; j++) out[k + j] /= n;
  }
  return out;
}

// ---- The 3D lobe ----

const LOBE_VS = `#version 300 es
layout(location = 0) in vec3 a_position;
uniform mat4 u_view_proj;
out vec3 v_position;
void main() {
  v_position = a_position;
  gl_Position = u_view_proj * vec4(a_position, 1.0);
}`;
const LOBE_FS = `#version 300 es
precision highp float;
in vec3 v_position;
uniform vec3 u_colour;
uniform float u_shade;
out vec4 colour;
void main() {
  // Flat shading from the screen-space derivatives of the position.
  vec3 n = normalize(cross(dFdx(v_position), dFdy(v_position)));
  float l = mix(1.0, 0.35 + 0.65 * abs(dot(n, normalize(vec3(0.4, -0.5, 0.8)))), u_shade);
  colour = vec4(u_colour * l, 1.0);
}`;

const lobe = { gl: null, prog: null, surface: null, lines: null };

function initLobe() {
  const c = $('lobe');
  const gl = c.getContext('webgl2', { antialias: true, preserveDrawingBuffer: true });
  lobe.gl = gl;
  lobe.prog = program(gl, LOBE_VS, LOBE_FS);
  lobe.surface = { vao: gl.createVertexArray(), buf: gl.createBuffer(), ib: gl.createBuffer(), count: 0 };
  lobe.lines = { vao: gl.createVertexArray(), buf: gl.createBuffer(), count: 0 };
  for (const o of [lobe.surface, lobe.lines]) {
    gl.bindVertexArray(o.vao);
    gl.bindBuffer(gl.ARRAY_BUFFER, o.buf);
    gl.enableVertexAttribArray(0);
    gl.vertexAttribPointer(0, 3, gl.FLOAT, false, 0, 0);
    if (o.ib) gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, o.ib);
  }
  gl.bindVertexArray(null);
  let last = null;
  c.onpointerdown = (e) => {
    last = [e.clientX, e.clientY];
    c.setPointerCapture(e.pointerId);
  };
  c.onpointermove = (e) => {
    if (!last) return;
    const v = state.view;
    v.phi_i = (((v.phi_i - (e.clientX - last[0]) * 0.5) % 360) + 360) % 360;
    v.theta_i = Math.min(89, Math.max(0, v.theta_i + (e.clientY - last[1]) * 0.3));
    last = [e.clientX, e.clientY];
    saveUrl();
    refresh();
  };
  c.onpointerup = () => (last = null);
}

async function refreshLobe() {
  const slot = state.slots[state.active];
  const v = state.view;
  const wi = spherical(v.theta_i * deg, v.phi_i * deg);
  const [nt, np] = LOBE_GRID;
  const a = await api('eval', { material: slot.material, wi, wo: { hemisphere: [nt, np] } });
  state.lobe = { wi, f: a.f };
  let max = 0;
  for (let k = 0; k < nt * np; k++) max = Math.max(max, lum(a.f, k));
  const pos = [];
  for (let j = 0; j < nt; j++) {
    const t = ((j + 0.5) / nt) * (Math.PI / 2);
    for (let k = 0; k < np; k++) {
      const d = spherical(t, (k / np) * 2 * Math.PI);
      const r = max > 0 ? lum(a.f, j * np + k) / max : 0;
      pos.push(d[0] * r, d[1] * r, d[2] * r);
    }
  }
  // The pole closes the surface at the mean of the first ring.
  let pole = 0;
  for (let k = 0; k < np; k++) pole += pos[3 * k + 2] / Math.cos((0.5 / nt) * (Math.PI / 2));
  pos.push(0, 0, pole / np);
  const idx = [];
  for (let k = 0; k < np; k++) idx.push(nt * np, k, (k + 1) % np);
  for (let j = 0; j + 1 < nt; j++) {
    for (let k = 0; k < np; k++) {
      const a0 = j * np + k, a1 = j * np + ((k + 1) % np);
      idx.push(a0, a0 + np, a1, a1, a0 + np, a1 + np);
    }
  }
  const gl = lobe.gl;
  gl.bindBuffer(gl.ARRAY_BUFFER, lobe.surface.buf);
  gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(pos), gl.DYNAMIC_DRAW);
  gl.bindVertexArray(lobe.surface.vao);
  gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, lobe.surface.ib);
  gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, new Uint32Array(idx), gl.DYNAMIC_DRAW);
  gl.bindVertexArray(null);
  lobe.surface.count = idx.length;
  // Axes: the tangent (x), bitangent (y), normal (z) and the incident direction.
  const lines = [0, 0, 0, 1.2, 0, 0, 0, 0, 0, 0, 1.2, 0, 0, 0, 0, 0, 0, 1.2, 0, 0, 0, ...wi.map((x) => 1.3 * x)];
  gl.bindBuffer(gl.ARRAY_BUFFER, lobe.lines.buf);
  gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(lines), gl.DYNAMIC_DRAW);
  lobe.lines.count = lines.length / 3;
  drawLobe();
}

function drawLobe() {
  const gl = lobe.gl;
  const c = $('lobe');
  gl.viewport(0, 0, c.width, c.height);
  gl.clearColor(1, 1, 1, 1);
  gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
  gl.enable(gl.DEPTH_TEST);
  gl.useProgram(lobe.prog);
  const vp = multiply(perspective(35, c.width / c.height, 0.1, 50), lookAt([2.2, -3.0, 2.4], [0, 0, 0.3], [0, 0, 1]));
  gl.uniformMatrix4fv(gl.getUniformLocation(lobe.prog, 'u_view_proj'), false, vp);
  const hexRgb = (h) => [1, 3, 5].map((k) => parseInt(h.slice(k, k + 2), 16) / 255);
  gl.uniform3fv(gl.getUniformLocation(lobe.prog, 'u_colour'), hexRgb(SLOT_COLOURS[state.active]));
  gl.uniform1f(gl.getUniformLocation(lobe.prog, 'u_shade'), 1);
  gl.bindVertexArray(lobe.surface.vao);
  gl.drawElements(gl.TRIANGLES, lobe.surface.count, gl.UNSIGNED_INT, 0);
  gl.uniform1f(gl.getUniformLocation(lobe.prog, 'u_shade'), 0);
  gl.bindVertexArray(lobe.lines.vao);
  gl.uniform3fv(gl.getUniformLocation(lobe.prog, 'u_colour'), [0.35, 0.4, 0.45]);
  gl.drawArrays(gl.LINES, 0, 6);
  gl.uniform3fv(gl.getUniformLocation(lobe.prog, 'u_colour'), [0.7, 0.15, 0.12]);
  gl.drawArrays(gl.LINES, 6, 2);
  gl.bindVertexArray(null);
}

// ---- Start ----

function download(name, text, type) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(new Blob([text], { type }));
  a.download = name;
  a.click();
  URL.revokeObjectURL(a.href);
}

function wire() {
  $('preset').onchange = () => $('preset').value && applyActive($('preset').value, { rebuild: true });
  $('model').onchange = () => {
    const m = { model: $('model').value };
    if (m.model === 'measured') m.file = state.files[0];
    applyActive(m, { rebuild: true });
  };
  $('text').oninput = () => {
    clearTimeout(textTimer);
    textTimer = setTimeout(() => {
      textTimer = null;
      applyActive($('text').value, { rebuild: true, keepText: true });
    }, 250);
  };
  document.querySelectorAll('input[name=textkind]').forEach((r) => (r.onchange = showText));
  $('download').onclick = () => download('material.toml', state.slots[state.active].toml, 'application/toml');
  $('export').onclick = async () => {
    try {
      const g = await api('glsl', { material: state.slots[state.active].material, target: $('target').value });
      download(`material.${g.target}.frag`, g.source, 'text/plain');
      showError(null);
    } catch (e) {
      showError(e);
    }
  };
  for (const name of Object.keys(state.models)) if (name !== 'measured' && name !== 'fakefur') $('fit-model').add(new Option(name, name));
  $('fit-model').value = 'ward';
  $('fit').onclick = () => fitActive().catch((e) => showError(e));
  const bind = (id, key, parse, redraw) => {
    const el = $(id);
    el.value = String(state.view[key]);
    el.oninput = () => {
      state.view[key] = parse(el.value);
      saveUrl();
      redraw();
    };
  };
  bind('rotation', 'rotation', Number, drawLit);
  bind('exposure', 'exposure', Number, drawLit);
  bind('object', 'object', String, () => showObject().catch((e) => status(`the object did not load: ${e.message}`)));
  bind('lighting', 'lighting', String, drawLit);
  $('log').checked = state.view.log;
  $('log').onchange = () => {
    state.view.log = $('log').checked;
    saveUrl();
    drawPolar();
  };
}

async function start() {
  const [models, presets, session] = await Promise.all([api('models'), api('presets'), api('session')]);
  Object.assign(state, { models, presets, session });
  const files = new Set();
  const collect = (v) => {
    if (v && typeof v === 'object') for (const [k, x] of Object.entries(v)) (k === 'file' && typeof x === 'string' ? files.add(x) : collect(x));
  };
  session.materials.forEach((m) => collect(m.material));
  state.files = [...files];
  $('preset').add(new Option('(none)', ''));
  for (const name of Object.keys(presets)) $('preset').add(new Option(`${name} (${presets[name].model})`, name));
  for (const name of Object.keys(models)) if (name !== 'measured' || state.files.length) $('model').add(new Option(name, name));
  for (const t of session.glsl_targets) $('target').add(new Option(t, t));
  $('target').value = 'gles300';
  const saved = loadUrl();
  if (saved) Object.assign(state.view, saved.view || {});
  const initial = saved ? saved.slots : session.materials.length ? session.materials.map((m) => m.material) : ['brushed_aluminium'];
  for (const [i, m] of initial.slice(0, MAX_SLOTS).entries()) {
    try {
      await setMaterial(i, m);
    } catch (e) {
      status(`material ${i + 1} of the link was refused: ${e.message}`);
      await setMaterial(i, 'brushed_aluminium');
    }
  }
  state.active = Math.min(saved?.active ?? 0, state.slots.length - 1);
  state.draft = structuredClone(state.slots[state.active].material);
  wire();
  initLit();
  await loadEnvironment();
  for (const m of await api('meshes')) $('object').add(new Option(`${m.name} (${m.file}, ${m.triangles} triangles, ${m.tangent} tangents)`, m.name));
  $('object').value = state.view.object;
  if (isMesh(state.view.object)) await loadMesh(state.view.object);
  initLobe();
  buildPanel();
  showText();
  saveUrl();
  await refreshNow();
}

// Runs of `step` per second over `n` runs after a fresh draw, each waited for by reading a
// pixel back (the benchmark's frame and pass rates).
function rate(n, step) {
  const gl = lit.gl;
  const px = new Uint8Array(4);
  drawLit();
  gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
  const t = performance.now();
  for (let i = 0; i < n; i++) {
    step();
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
  }
  return (n * 1000) / (performance.now() - t);
}

// What the browser tests read and drive (crates/lobes-explore/tests/browser.rs).
window.lobesExplore = {
  state,
  ready: start().catch((e) => {
    status(`the explorer failed to start: ${e.message}`);
    throw e;
  }),
  // Resolves once no request or timer is under way twice in a row, 30 ms apart.
  settled: async () => {
    let quiet = 0;
    while (quiet < 2) {
      await new Promise((r) => setTimeout(r, 30));
      quiet = inflight === 0 && !commitTimer && !refreshTimer && !textTimer ? quiet + 1 : 0;
    }
  },
  readLinear,
  drawLit,
  accumulate,
  // Compiles and links a fragment library under each of the lit view's mains (point light and
  // studio; sphere, disc, no object and mesh).
  compile: (library) => {
    try {
      for (const lighting of ['point', 'studio']) for (const object of ['sphere', 'disc', 'none', 'mesh']) litProgram(library, lighting, object);
      return null;
    } catch (e) {
      return e.message;
    }
  },
  polarDirs,
  // Frames per second of the lit view: `frames` redraws, each waited for by reading a pixel back.
  frameRate: (frames) => rate(frames, drawLit),
  // Studio passes per second: `passes` passes after a fresh start, waited for as above.
  passRate: (passes) => rate(passes, pass),
  // Studio previews per second (drawLit after a change draws one).
  previewRate: (previews) => rate(previews, drawLit),
};
