// model.js — the dashboard's state, without the DOM: form defaults, the v1 request built
// from a form state, the URL encoding of a view, the JSON-pointer → form-field mapping and
// the CSV profile parser. Pure functions only, so tests/e2e/unit.test.mjs can run them in node.

// Form state, in the units shown beside the fields. The defaults are the paper's Fig. 7
// joint (dipped, 7 mm gap, 1 mm step-up, 10 mm dip over 0.5 m, 80 km/h, 100 kN) and a
// speed sweep of the same joint for the vs-speed plots (Figs 8, 13, 16).
export const DEFAULTS = Object.freeze({
  type: 'dipped',
  gap_mm: 7,
  h_mm: 1,
  step: 'up',
  dip_depth_mm: 10,
  dip_length_m: 0.5,
  profile_csv: '',
  speed_kmh: 80,
  sweep: true,
  sweep_from: 20,
  sweep_to: 200,
  sweep_step: 20,
  static_load_kn: 100,
  wheel_radius_m: 0.46,
  unsprung_mass_kg: 600,
  wheel_stiffness_n_per_m: '',
  wheel_damping_ns_per_m: '',
  hertz_constant_n_per_m1_5: '',
  preset: 'wu-thompson-2003',
  rad_model: 'cnossos',
  track_type: '',
  wheel_diameter_mm: '',
  wheel_roughness: '',
  rail_roughness: '',
  window_s: 0.125,
  bands_lo: '',
  bands_hi: '',
  joint_spacing_m: 18,
  family_field: '',
  family_values: '',
});

// Second sweep axis of the vs-speed plots (one curve per value, as in Figs 8, 9, 13, 15):
// the request's "sweep" member name → label and unit.
export const FAMILY_FIELDS = Object.freeze({
  height_difference_mm: ['height difference', 'mm'],
  dip_depth_mm: ['dip depth', 'mm'],
  dip_length_m: ['dip length', 'm'],
  gap_mm: ['gap', 'mm'],
  static_load_kn: ['static load', 'kN'],
});
const FAMILY_GROUP = { height_difference_mm: 'joint', dip_depth_mm: 'joint', dip_length_m: 'joint', gap_mm: 'joint', static_load_kn: 'vehicle' };

const NUMERIC = new Set(Object.keys(DEFAULTS).filter((k) => typeof DEFAULTS[k] === 'number'));
const BOOLEAN = new Set(Object.keys(DEFAULTS).filter((k) => typeof DEFAULTS[k] === 'boolean'));

// Where each state key goes in the request: the JSON pointer the server names in a problem.
export const POINTERS = Object.freeze({
  type: '/joint/type',
  gap_mm: '/joint/gap_mm',
  h_mm: '/joint/height_difference_mm',
  dip_depth_mm: '/joint/dip_depth_mm',
  dip_length_m: '/joint/dip_length_m',
  profile_csv: '/joint/profile',
  speed_kmh: '/vehicle/speed_kmh',
  sweep_from: '/vehicle/speeds_kmh',
  static_load_kn: '/vehicle/static_load_kn',
  wheel_radius_m: '/vehicle/wheel_radius_m',
  unsprung_mass_kg: '/vehicle/unsprung_mass_kg',
  wheel_stiffness_n_per_m: '/vehicle/wheel_stiffness_n_per_m',
  wheel_damping_ns_per_m: '/vehicle/wheel_damping_ns_per_m',
  hertz_constant_n_per_m1_5: '/vehicle/hertz_constant_n_per_m1_5',
  preset: '/track',
  rad_model: '/radiation/model',
  track_type: '/radiation/track_type',
  wheel_diameter_mm: '/radiation/wheel_diameter_mm',
  wheel_roughness: '/radiation/wheel_roughness',
  rail_roughness: '/radiation/rail_roughness',
  window_s: '/analysis/window_s',
  bands_lo: '/analysis/bands_hz',
  joint_spacing_m: '/analysis/joint_spacing_m',
  family_values: '/sweep',
});

// The state key whose field shows a problem at `pointer`: the longest POINTERS entry that
// is the pointer itself or one of its ancestors ("/vehicle/speeds_kmh/3" → sweep_from).
// Sweep axes the server reports under "/sweep/<name>" map back to the vehicle fields.
export function fieldForPointer(pointer) {
  if (typeof pointer !== 'string' || pointer === '') return null;
  let p = pointer;
  if (/^\/sweep\/speeds?_kmh(\/|$)/.test(p)) p = '/vehicle/speeds_kmh';
  let best = null;
  let bestLen = -1;
  for (const [key, ptr] of Object.entries(POINTERS)) {
    if ((p === ptr || p.startsWith(ptr + '/')) && ptr.length > bestLen) {
      best = key;
      bestLen = ptr.length;
    }
  }
  return best;
}

// Coerces raw (string) values to the types of DEFAULTS; unknown keys are dropped.
export function normalise(raw) {
  const s = { ...DEFAULTS };
  for (const k of Object.keys(DEFAULTS)) {
    if (!(k in raw)) continue;
    const v = raw[k];
    if (NUMERIC.has(k)) {
      const n = typeof v === 'number' ? v : Number(String(v).trim());
      s[k] = String(v).trim() === '' ? NaN : n;
    } else if (BOOLEAN.has(k)) {
      s[k] = v === true || v === 'true' || v === '1' || v === 1 || v === 'on';
    } else {
      s[k] = v == null ? '' : String(v);
    }
  }
  return s;
}

// The speeds of the sweep, from..to by step, inclusive (within rounding), at most `max`.
export function sweepSpeeds(s, max = 1000) {
  const out = [];
  const { sweep_from: a, sweep_to: b, sweep_step: d } = s;
  if (![a, b, d].every(Number.isFinite) || d <= 0 || b < a) return out;
  for (let i = 0; out.length < max; i++) {
    const v = a + i * d;
    if (v > b + 1e-9 * Math.max(1, Math.abs(b))) break;
    out.push(Math.round(v * 1e6) / 1e6);
  }
  return out;
}

// Parses a measured profile: two columns x (m), dip (mm, positive downwards), separated by
// commas, semicolons, tabs or spaces; '#' comments and a non-numeric header line are
// skipped. Returns {x_m, dip_mm} or throws an Error whose message names the line.
export function parseProfileCsv(text) {
  const x_m = [];
  const dip_mm = [];
  const lines = String(text).split(/\r\n|\n|\r/);
  lines.forEach((line, i) => {
    const t = line.replace(/#.*$/, '').trim();
    if (t === '') return;
    const cells = t.split(/\s*[,;\t]\s*|\s+/).filter((c) => c !== '');
    const nums = cells.map(Number);
    if (cells.length < 2 || nums.slice(0, 2).some((n) => !Number.isFinite(n))) {
      if (x_m.length === 0 && cells.some((c) => /[a-z]/i.test(c))) return; // header
      throw new Error(`line ${i + 1}: expected two numbers "x_m, dip_mm", got "${line.trim()}"`);
    }
    x_m.push(nums[0]);
    dip_mm.push(nums[1]);
  });
  if (x_m.length < 2) throw new Error('a profile needs at least two points "x_m, dip_mm"');
  return { x_m, dip_mm };
}

function put(obj, key, v) {
  if (typeof v === 'number' ? Number.isFinite(v) : v !== '' && v != null) obj[key] = v;
}

// An optional number typed as text (blank: left out, server default). What does not read
// as a number is sent as typed, so the server names the field in its message.
function putNumber(obj, key, v) {
  const t = String(v ?? '').trim();
  if (t !== '') obj[key] = Number.isFinite(Number(t)) ? Number(t) : t;
}

// The values of the second sweep axis: numbers separated by commas, semicolons or spaces.
export function parseList(text) {
  const cells = String(text).split(/[\s,;]+/).filter((c) => c !== '');
  const out = cells.map(Number);
  const bad = cells.find((c, i) => !Number.isFinite(out[i]));
  if (bad !== undefined) throw new Error(`"${bad}" is not a number; give values separated by commas`);
  return out;
}

// The v1 request for form state s. opts.speeds: a list → vehicle.speeds_kmh, else the
// single s.speed_kmh; opts.history / opts.geometry select the bulky outputs. Blank optional
// fields are left out so the server's defaults apply. A NaN left in a required numeric field
// is sent as null, so the server reports the field by its own rules.
export function buildRequest(s, opts = {}) {
  const num = (v) => (Number.isFinite(v) ? v : null);
  const joint = { type: s.type };
  joint.gap_mm = num(s.gap_mm);
  if (s.type === 'profile') {
    joint.profile = parseProfileCsv(s.profile_csv);
  } else {
    const h = num(s.h_mm);
    joint.height_difference_mm = h === null ? null : s.step === 'down' ? -Math.abs(h) : Math.abs(h);
    if (s.type === 'dipped') {
      joint.dip_depth_mm = num(s.dip_depth_mm);
      joint.dip_length_m = num(s.dip_length_m);
    }
  }
  const vehicle = {};
  if (Array.isArray(opts.speeds)) vehicle.speeds_kmh = opts.speeds;
  else vehicle.speed_kmh = num(s.speed_kmh);
  vehicle.static_load_kn = num(s.static_load_kn);
  put(vehicle, 'wheel_radius_m', s.wheel_radius_m);
  put(vehicle, 'unsprung_mass_kg', s.unsprung_mass_kg);
  putNumber(vehicle, 'wheel_stiffness_n_per_m', s.wheel_stiffness_n_per_m);
  putNumber(vehicle, 'wheel_damping_ns_per_m', s.wheel_damping_ns_per_m);
  putNumber(vehicle, 'hertz_constant_n_per_m1_5', s.hertz_constant_n_per_m1_5);
  const req = { joint, vehicle };
  if (opts.family && s.family_field && FAMILY_FIELDS[s.family_field] && String(s.family_values).trim() !== '') {
    req.sweep = { [s.family_field]: parseList(s.family_values) };
    delete req[FAMILY_GROUP[s.family_field]][s.family_field];
  }
  if (s.preset) req.track = { preset: s.preset };
  req.output = { history: !!opts.history, geometry: !!opts.geometry };
  const analysis = {};
  put(analysis, 'window_s', s.window_s);
  const lo = String(s.bands_lo).trim();
  const hi = String(s.bands_hi).trim();
  if (lo !== '' || hi !== '') analysis.bands_hz = [lo === '' ? null : Number(lo), hi === '' ? null : Number(hi)];
  put(analysis, 'joint_spacing_m', s.joint_spacing_m);
  if (Object.keys(analysis).length) req.analysis = analysis;
  if (opts.radiation !== false) {
    const radiation = {};
    put(radiation, 'model', s.rad_model);
    put(radiation, 'track_type', s.track_type);
    putNumber(radiation, 'wheel_diameter_mm', s.wheel_diameter_mm);
    put(radiation, 'wheel_roughness', s.wheel_roughness);
    put(radiation, 'rail_roughness', s.rail_roughness);
    if (Object.keys(radiation).length) req.radiation = radiation;
  }
  return req;
}

// A short human label of a state, for legends of overlaid runs.
export function describe(s) {
  const load = `${s.static_load_kn} kN`;
  if (s.type === 'profile') return `measured profile, ${s.gap_mm} mm gap, ${load}`;
  const h = `${s.h_mm} mm step-${s.step === 'down' ? 'down' : 'up'}`;
  const gap = `${s.gap_mm} mm gap`;
  if (s.type === 'flat') return `flat, ${gap}, ${h}, ${load}`;
  return `dipped ${s.dip_depth_mm} mm/${s.dip_length_m} m, ${gap}, ${h}, ${load}`;
}

// The URL fragment of a view: the current state and the pinned runs, each as its
// differences from DEFAULTS, so a default view has an empty fragment.
function diff(s) {
  const d = {};
  for (const k of Object.keys(DEFAULTS)) {
    const v = s[k];
    const dv = DEFAULTS[k];
    if (typeof dv === 'number' ? !(v === dv || (Number.isNaN(v) && Number.isNaN(dv))) : v !== dv) {
      d[k] = typeof v === 'number' && Number.isNaN(v) ? '' : v;
    }
  }
  return d;
}

export function encodeView(view) {
  const p = new URLSearchParams();
  for (const [k, v] of Object.entries(diff(view.state))) p.set(k, String(v));
  if (view.caseSpeed != null && view.caseSpeed !== view.state.speed_kmh) p.set('show', String(view.caseSpeed));
  for (const pin of view.pins || []) p.append('pin', JSON.stringify(diff(pin)));
  return p.toString();
}

export function decodeView(fragment) {
  const p = new URLSearchParams(String(fragment || '').replace(/^[#?]/, ''));
  const raw = {};
  for (const [k, v] of p.entries()) if (k in DEFAULTS) raw[k] = v;
  const pins = [];
  for (const v of p.getAll('pin')) {
    try {
      const o = JSON.parse(v);
      if (o && typeof o === 'object') pins.push(normalise(o));
    } catch {
      /* a damaged pin is dropped, the rest of the view still loads */
    }
  }
  const show = p.has('show') ? Number(p.get('show')) : null;
  return { state: normalise(raw), pins, caseSpeed: Number.isFinite(show) ? show : null, empty: p.toString() === '' };
}
