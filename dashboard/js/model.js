// model.js — the dashboard's state, without the DOM: form defaults, the v1 request built
// from a form state, the URL encoding of a view, the JSON-pointer → form-field mapping and
// the CSV profile parser. Pure functions only, so tests/e2e/unit.test.mjs can run them in node.

// The example in the measured-profile box: the paper's Fig. 7 joint (10 mm dip over 0.5 m
// each side, 1 mm step-up) sampled as a straightedge survey would give it, every 50 mm
// (25 mm next to the gap), x from the gap centre, dip positive downwards.
export const PROFILE_EXAMPLE = `# Fig. 7 joint sampled every 50 mm (25 mm next to the gap)
x_m,dip_mm
${profileExamplePoints().join('\n')}
`;

function profileExamplePoints() {
  const xs = [0.004, 0.025, 0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6];
  return [...xs.map((x) => -x).reverse(), ...xs].map((x) => {
    const u = Math.max(0, 1 - Math.abs(x) / 0.5);
    const dip = 10 * u * u - (x > 0 ? 1 : 0);
    return `${x.toFixed(3)},${dip.toFixed(2)}`;
  });
}

// The track parameters the form offers when the preset is "parameters": the request's
// track.<group>.<field> (docs/api.md), all in the API's SI units; blank fields take Table 1.
// [state key, group, field, label, unit, Table 1 value]
export const TRACK_FIELDS = Object.freeze([
  ['pad_stiffness_n_per_m2', 'pad', 'stiffness_n_per_m2', 'Pad stiffness', 'N/m²', 5.83e8],
  ['pad_loss_factor', 'pad', 'loss_factor', 'Pad loss factor', '', 0.25],
  ['sleeper_mass_kg_per_m', 'sleeper', 'mass_kg_per_m', 'Sleeper mass (half, per rail)', 'kg/m', 270],
  ['ballast_stiffness_n_per_m2', 'ballast', 'stiffness_n_per_m2', 'Ballast stiffness', 'N/m²', 8.33e7],
  ['ballast_loss_factor', 'ballast', 'loss_factor', 'Ballast loss factor', '', 1],
  ['rail_youngs_modulus_n_per_m2', 'rail', 'youngs_modulus_n_per_m2', "Young's modulus", 'N/m²', 2.1e11],
  ['rail_shear_modulus_n_per_m2', 'rail', 'shear_modulus_n_per_m2', 'Shear modulus', 'N/m²', 0.77e11],
  ['rail_density_kg_per_m3', 'rail', 'density_kg_per_m3', 'Density', 'kg/m³', 7850],
  ['rail_loss_factor', 'rail', 'loss_factor', 'Rail loss factor', '', 0.01],
  ['rail_area_m2', 'rail', 'area_m2', 'Cross-section area', 'm²', 7.69e-3],
  ['rail_area_moment_m4', 'rail', 'area_moment_m4', 'Area moment', 'm⁴', 30.55e-6],
  ['rail_shear_coefficient', 'rail', 'shear_coefficient', 'Shear coefficient', '', 0.4],
]);

// The preset value that sends the track parameters of the form instead of a preset.
export const TRACK_PARAMETERS = 'parameters';

// Form state, in the units shown beside the fields. The defaults are the paper's Fig. 7
// joint (dipped, 7 mm gap, 1 mm step-up, 10 mm dip over 0.5 m, 80 km/h, 100 kN) and a
// speed sweep of the same joint for the vs-speed plots (Figs 8, 13, 16), from 40 km/h: below
// it the impact outlasts the default 0.125 s window, which the server then lengthens with a
// warning, and a first view should not open with warnings.
export const DEFAULTS = Object.freeze({
  type: 'dipped',
  gap_mm: 7,
  h_mm: 1,
  step: 'up',
  dip_by: 'depth',
  dip_depth_mm: 10,
  dip_angle_mrad: 80,
  dip_length_m: 0.5,
  profile_csv: PROFILE_EXAMPLE,
  speed_kmh: 80,
  sweep: true,
  sweep_from: 40,
  sweep_to: 200,
  sweep_step: 20,
  static_load_kn: 100,
  wheel_radius_m: 0.46,
  unsprung_mass_kg: 600,
  wheel_stiffness_n_per_m: '',
  wheel_damping_ns_per_m: '',
  hertz_constant_n_per_m1_5: '',
  preset: 'wu-thompson-2003',
  ...Object.fromEntries(TRACK_FIELDS.map(([key]) => [key, ''])),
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
  // the train for the pass-by level at 7.5 m (request "train"): an intercity train of eight
  // 26.4 m coaches on two bogies (2.5 m wheelbase, 15.4 m between bogie centres)
  train: true,
  train_vehicles: 8,
  train_axles_per_vehicle: 4,
  train_length_m: 26.4,
  train_axle_positions_m: '3.0, 5.5, 20.9, 23.4',
  train_axle_spacing_m: '',
  train_receiver_distance_m: '',
  train_receiver_height_m: '',
  // where the view came from, shown above the cards (a joint opened from the inventory
  // page: inventory-model.js caseState)
  origin: '',
});

// Second sweep axis of the vs-speed plots (one curve per value, as in Figs 8, 9, 13, 15):
// the request's "sweep" member name → label and unit.
export const FAMILY_FIELDS = Object.freeze({
  height_difference_mm: ['height difference', 'mm'],
  dip_depth_mm: ['dip depth', 'mm'],
  dip_angle_mrad: ['dip angle 2α', 'mrad'],
  dip_length_m: ['dip length', 'm'],
  gap_mm: ['gap', 'mm'],
  static_load_kn: ['static load', 'kN'],
});
const FAMILY_GROUP = { height_difference_mm: 'joint', dip_depth_mm: 'joint', dip_angle_mrad: 'joint', dip_length_m: 'joint', gap_mm: 'joint', static_load_kn: 'vehicle' };
// A dip is given by its depth or by its angle, never both: sweeping one drops the other.
const DIP_ALTERNATIVE = { dip_depth_mm: 'dip_angle_mrad', dip_angle_mrad: 'dip_depth_mm' };

const NUMERIC = new Set(Object.keys(DEFAULTS).filter((k) => typeof DEFAULTS[k] === 'number'));
const BOOLEAN = new Set(Object.keys(DEFAULTS).filter((k) => typeof DEFAULTS[k] === 'boolean'));

// Where each state key goes in the request: the JSON pointer the server names in a problem.
export const POINTERS = Object.freeze({
  type: '/joint/type',
  gap_mm: '/joint/gap_mm',
  h_mm: '/joint/height_difference_mm',
  dip_depth_mm: '/joint/dip_depth_mm',
  dip_angle_mrad: '/joint/dip_angle_mrad',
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
  ...Object.fromEntries(TRACK_FIELDS.map(([key, g, f]) => [key, `/track/${g}/${f}`])),
  rad_model: '/radiation/model',
  track_type: '/radiation/track_type',
  wheel_diameter_mm: '/radiation/wheel_diameter_mm',
  wheel_roughness: '/radiation/wheel_roughness',
  rail_roughness: '/radiation/rail_roughness',
  window_s: '/analysis/window_s',
  bands_lo: '/analysis/bands_hz',
  joint_spacing_m: '/analysis/joint_spacing_m',
  family_values: '/sweep',
  train: '/train',
  train_vehicles: '/train/vehicles',
  train_axles_per_vehicle: '/train/axles_per_vehicle',
  train_length_m: '/train/length_m',
  train_axle_positions_m: '/train/axle_positions_m',
  train_axle_spacing_m: '/train/axle_spacing_m',
  train_receiver_distance_m: '/train/receiver_distance_m',
  train_receiver_height_m: '/train/receiver_height_m',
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

// What the user calls the request's fields: the words of the form's labels.
const WORDS = Object.freeze({
  joint: 'joint', vehicle: 'vehicle', track: 'track', analysis: 'noise analysis', radiation: 'noise', sweep: 'curves of the second axis',
  type: 'joint type', gap_mm: 'gap width', height_difference_mm: 'height difference', dip_depth_mm: 'dip depth', dip_angle_mrad: 'dip angle', dip_length_m: 'dip length',
  profile: 'profile', x_m: 'profile x', dip_mm: 'profile dip',
  speed_kmh: 'speed', speeds_kmh: 'sweep speeds', static_load_kn: 'static wheel load', wheel_radius_m: 'wheel radius',
  unsprung_mass_kg: 'unsprung mass', wheel_stiffness_n_per_m: 'wheel stiffness', wheel_damping_ns_per_m: 'wheel damping',
  hertz_constant_n_per_m1_5: 'Hertz constant', preset: 'track preset', receptance_fit: 'eq. (5) coefficients',
  model: 'radiation model', track_type: 'track type', wheel_diameter_mm: 'wheel diameter', wheel_roughness: 'wheel roughness',
  rail_roughness: 'rail roughness', window_s: 'averaging window', bands_hz: 'bands', joint_spacing_m: 'joint spacing',
  vehicles: 'vehicles', axles_per_vehicle: 'axles per vehicle', length_m: 'vehicle length', axle_positions_m: 'axle positions', axle_spacing_m: 'axle spacing', receiver_distance_m: 'receiver distance', receiver_height_m: 'receiver height',
  rolling_noise_dba: 'rolling noise', sound_power_dba: 'A-weighted sound power', equivalent_continuous_dba: 'equivalent continuous level',
});

// A JSON pointer of the request in the form's words: "/joint/gap_mm" → "gap width",
// "/vehicle/speeds_kmh/3" → "sweep speeds, value 4", "/track/pad/stiffness_n_per_m2" →
// "pad stiffness".
export function pointerWords(pointer) {
  const segs = String(pointer || '').split('/').slice(1).filter((x) => x !== '');
  if (!segs.length) return 'the request';
  const n = /^\d+$/.test(segs[segs.length - 1]) ? Number(segs.pop()) + 1 : null;
  const track = segs[0] === 'track' && TRACK_FIELDS.find(([, g, f]) => g === segs[1] && f === segs[2]);
  const last = segs[segs.length - 1];
  const name = track ? track[3].toLowerCase() : segs[0] === 'track' && segs.length === 2 && last !== 'preset' && last !== 'receptance_fit' ? `${last} parameters` : WORDS[last] || segs.join(' ').replace(/_/g, ' ');
  return n === null ? name : `${name}, value ${n}`;
}

// A server message in the user's words: every JSON pointer it quotes becomes the field's
// name ("/joint/gap_mm must be in [0, 100] mm (got -5)" → "Gap width must be in [0, 100] mm
// (got -5)"), and a field name it quotes (rolling_noise_dba) becomes words. atField: the
// message goes beside its field, so a leading "<pointer>: " is dropped.
export function inWords(text, { atField = false } = {}) {
  const t = String(text ?? '')
    .replace(atField ? /^\/[A-Za-z0-9_/]+: (?=\S)/ : /$^/, '')
    .replace(/(^|[\s(])((?:\/[A-Za-z0-9_]+)+)/g, (m, pre, ptr) => pre + pointerWords(ptr))
    .replace(/\b[a-z]+(?:_[a-z0-9]+)+\b/g, (w) => WORDS[w] || w);
  return t.charAt(0).toUpperCase() + t.slice(1);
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

// Parses a measured profile: two columns x (m), dip (mm, positive downwards), one point per
// line; '#' comments and a non-numeric header line are skipped. Columns are separated by
// commas or spaces, or, in a file where any line has a ';' or a tab, by ';', tabs, spaces
// or a comma and a space, and a comma in a number is then a decimal comma (`-0,50;0,0`, as a spreadsheet in a
// decimal-comma locale saves it). Returns {x_m, dip_mm} or throws an Error whose message
// names the line.
export function parseProfileCsv(text) {
  const x_m = [];
  const dip_mm = [];
  const lines = String(text).split(/\r\n|\n|\r/).map((l) => l.replace(/#.*$/, '').trim());
  const decimalComma = lines.some((t) => /[;\t]/.test(t));
  const split = decimalComma ? /\s*[;\t]\s*|\s*,\s+|\s+/ : /\s*,\s*|\s+/;
  const number = (c) => Number(decimalComma ? c.replace(/^([+-]?\d*),(\d)/, '$1.$2') : c);
  lines.forEach((t, i) => {
    if (t === '') return;
    const cells = t.split(split).filter((c) => c !== '');
    const nums = cells.map(number);
    if (cells.length === 2 && nums.every(Number.isFinite)) {
      x_m.push(nums[0]);
      dip_mm.push(nums[1]);
      return;
    }
    if (x_m.length === 0 && cells.some((c) => /[a-z]/i.test(c) && !Number.isFinite(number(c)))) return; // header
    const where = `line ${i + 1} ("${t}")`;
    if (!decimalComma && cells.length > 2 && /\d,\d/.test(t) && !t.includes('.')) {
      throw new Error(`${where}: ${cells.length} numbers where two columns "x_m, dip_mm" are expected. If the file uses decimal commas, separate the two columns with ";" or a tab.`);
    }
    if (cells.length !== 2) throw new Error(`${where}: ${cells.length} value${cells.length === 1 ? '' : 's'} where two columns "x_m, dip_mm" are expected.`);
    throw new Error(`${where}: "${cells[nums.findIndex((n) => !Number.isFinite(n))]}" is not a number.`);
  });
  if (x_m.length < 2) throw new Error('A profile needs at least two points, one "x_m, dip_mm" per line.');
  return { x_m, dip_mm };
}

// The stretch of a force history [t0, t1] (s) to open the time plots on: from the first to
// the last sample where the dynamic force |f - W| reaches `frac` of its maximum, widened by
// `pad` of that length on each side (at least `minPadS`) and kept within the record. Null
// for a history without a dynamic force.
export function impactSpan(time_s, force_kn, static_kn, { frac = 0.2, pad = 0.25, minPadS = 0.002 } = {}) {
  if (!Array.isArray(time_s) || !Array.isArray(force_kn) || !Number.isFinite(static_kn)) return null;
  const n = Math.min(time_s.length, force_kn.length);
  let max = 0;
  for (let i = 0; i < n; i++) if (Number.isFinite(force_kn[i])) max = Math.max(max, Math.abs(force_kn[i] - static_kn));
  if (!(max > 0)) return null;
  let a = -1;
  let b = -1;
  for (let i = 0; i < n; i++) {
    if (Math.abs(force_kn[i] - static_kn) >= frac * max) {
      if (a < 0) a = i;
      b = i;
    }
  }
  const w = Math.max(minPadS, pad * (time_s[b] - time_s[a]));
  return [Math.max(time_s[0], time_s[a] - w), Math.min(time_s[n - 1], time_s[b] + w)];
}

// Palette indices for the runs on the plots. Each run keeps the index it already has
// (r.colour) unless an earlier run in `runs` holds it, so a pinned run keeps its colour and
// the next run gets a new one; the curves of a run's second sweep axis (r.families of them)
// take further free indices (r.familyColours, the first is r.colour). Indices repeat only
// when the palette of `size` colours is used up.
export function assignColours(runs, size) {
  const used = new Set();
  const keep = (c) => Number.isInteger(c) && c >= 0 && c < size && !used.has(c) && used.add(c) && true;
  let spill = 0;
  const free = () => {
    for (let k = 0; k < size; k++) {
      if (!used.has(k)) {
        used.add(k);
        return k;
      }
    }
    return spill++ % size;
  };
  // first every index a run already has and may keep, then new ones for the others
  const slots = runs.map((r) => {
    const old = [r.colour, ...(Array.isArray(r.familyColours) ? r.familyColours.slice(1) : [])];
    return Array.from({ length: Math.max(1, r.families || 1) }, (_, j) => (keep(old[j]) ? old[j] : null));
  });
  runs.forEach((r, i) => {
    r.familyColours = slots[i].map((c) => (c === null ? free() : c));
    r.colour = r.familyColours[0];
  });
  return runs;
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

// The request's track for the preset "parameters": the typed values in their groups (blank
// fields are left out and take Table 1 on the server, which then fits eq. (5)).
function trackParameters(s) {
  const track = {};
  for (const [key, group, field] of TRACK_FIELDS) {
    const g = track[group] || {};
    putNumber(g, field, s[key]);
    if (Object.keys(g).length) track[group] = g;
  }
  return track;
}

// Runs read() and tags what it throws with the state key of the field it read (fieldKey),
// so the page marks that field.
function reading(key, read) {
  try {
    return read();
  } catch (e) {
    e.fieldKey = key;
    throw e;
  }
}

// The request's train (pass-by level): the axle positions of one vehicle when given, else
// a uniform axle spacing.
function trainOf(s) {
  const num = (v) => (Number.isFinite(v) ? v : null);
  const train = { vehicles: num(s.train_vehicles), axles_per_vehicle: num(s.train_axles_per_vehicle), length_m: num(s.train_length_m) };
  if (String(s.train_axle_positions_m).trim() !== '') train.axle_positions_m = reading('train_axle_positions_m', () => parseList(s.train_axle_positions_m));
  else putNumber(train, 'axle_spacing_m', s.train_axle_spacing_m);
  putNumber(train, 'receiver_distance_m', s.train_receiver_distance_m);
  putNumber(train, 'receiver_height_m', s.train_receiver_height_m);
  return train;
}

// The v1 request for form state s. opts.speeds: a list → vehicle.speeds_kmh, else the
// single s.speed_kmh; opts.history / opts.geometry / opts.receptance select the bulky outputs;
// opts.radiation / opts.train false leave those sections out (a server without them). Blank optional
// fields are left out so the server's defaults apply. A NaN left in a required numeric field
// is sent as null, so the server reports the field by its own rules.
export function buildRequest(s, opts = {}) {
  const num = (v) => (Number.isFinite(v) ? v : null);
  const joint = { type: s.type };
  joint.gap_mm = num(s.gap_mm);
  if (s.type === 'profile') {
    joint.profile = reading('profile_csv', () => parseProfileCsv(s.profile_csv));
  } else {
    const h = num(s.h_mm);
    joint.height_difference_mm = h === null ? null : s.step === 'down' ? -Math.abs(h) : Math.abs(h);
    if (s.type === 'dipped') {
      if (s.dip_by === 'angle') joint.dip_angle_mrad = num(s.dip_angle_mrad);
      else joint.dip_depth_mm = num(s.dip_depth_mm);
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
    req.sweep = { [s.family_field]: reading('family_values', () => parseList(s.family_values)) };
    delete req[FAMILY_GROUP[s.family_field]][s.family_field];
    if (DIP_ALTERNATIVE[s.family_field]) delete joint[DIP_ALTERNATIVE[s.family_field]];
  }
  if (s.preset === TRACK_PARAMETERS) req.track = trackParameters(s);
  else if (s.preset) req.track = { preset: s.preset };
  req.output = { history: !!opts.history, geometry: !!opts.geometry };
  if (opts.receptance) req.output.receptance = true;
  const analysis = {};
  put(analysis, 'window_s', s.window_s);
  const lo = String(s.bands_lo).trim();
  const hi = String(s.bands_hi).trim();
  if (lo !== '' || hi !== '') analysis.bands_hz = [lo === '' ? null : Number(lo), hi === '' ? null : Number(hi)];
  put(analysis, 'joint_spacing_m', s.joint_spacing_m);
  if (Object.keys(analysis).length) req.analysis = analysis;
  if (s.train && opts.train !== false) req.train = trainOf(s);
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
  const dip = s.dip_by === 'angle' ? `2α ${s.dip_angle_mrad} mrad` : `${s.dip_depth_mm} mm`;
  return `dipped ${dip}/${s.dip_length_m} m, ${gap}, ${h}, ${load}`;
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
