// inventory-model.js — the inventory page without the DOM: the line layout of the strip
// chart (sections end to end), the strip chart's series, the labels of sections and
// joints, and the detail view of one case (the form state of index.html built from the
// exact predict request the inventory ran). Pure functions only, tested in node by
// tests/e2e/unit.test.mjs.
import { DEFAULTS, TRACK_FIELDS, TRACK_PARAMETERS, encodeView } from './model.js';

// The line of the strip chart: the sections of the summary (section_levels, in input
// order) laid end to end, each from start_m to end_m of line chainage. A joint's line
// chainage is its section's start + its chainage in the section.
export function lineLayout(sectionLevels) {
  let at = 0;
  return (Array.isArray(sectionLevels) ? sectionLevels : []).map((s) => {
    const length = Number(s.length_m);
    const sec = { id: String(s.section_id), start_m: at, end_m: at + length, length_m: length, speed_kmh: s.speed_kmh, traffic: Array.isArray(s.traffic) ? s.traffic : [], joints: s.joints };
    at += length;
    return sec;
  });
}

// "S3 · 160 km/h (reg 140 km/h)": the section, its line speed and every traffic speed that
// differs from it.
export function sectionLabel(sec) {
  const v = (x) => `${Number(x).toLocaleString('en', { maximumFractionDigits: 1 })} km/h`;
  const own = sec.traffic.filter((t) => Number.isFinite(t.speed_kmh) && t.speed_kmh !== sec.speed_kmh).map((t) => `${t.train} ${v(t.speed_kmh)}`);
  const speed = Number.isFinite(sec.speed_kmh) ? ` · ${v(sec.speed_kmh)}` : '';
  return `${sec.id}${speed}${own.length ? ` (${own.join(', ')})` : ''}`;
}

// The strip chart's data from the joints (rows of the JSON joints table): one point per
// joint at its line chainage, sorted along the line. Returns {x, ratio, excess, joints}
// (joints[i] is the row drawn at x[i]) and the joints whose section is not in the layout
// (missing).
export function stripSeries(joints, layout) {
  const start = new Map(layout.map((s) => [s.id, s.start_m]));
  const placed = [];
  const missing = [];
  for (const j of joints) {
    const s0 = start.get(String(j.section_id));
    if (s0 === undefined || !Number.isFinite(j.chainage_m)) missing.push(j);
    else placed.push([s0 + j.chainage_m, j]);
  }
  placed.sort((a, b) => a[0] - b[0]);
  const num = (v) => (Number.isFinite(v) ? v : null);
  return {
    x: placed.map((p) => p[0]),
    ratio: placed.map((p) => num(p[1].peak_force_ratio_max)),
    excess: placed.map((p) => num(p[1].excess_over_rolling_dba_max)),
    joints: placed.map((p) => p[1]),
    missing,
  };
}

// The train entry of a joint (index into its "trains") with the highest peak force ratio:
// the case a click on the strip chart opens.
export function worstTrain(joint) {
  const t = Array.isArray(joint.trains) ? joint.trains : [];
  let best = 0;
  t.forEach((x, i) => {
    if (Number.isFinite(x.peak_force_ratio) && !(x.peak_force_ratio <= t[best].peak_force_ratio)) best = i;
  });
  return t.length ? best : -1;
}

// A number as the page shows it: fixed digits, '–' for none.
export function fixed(v, digits) {
  return Number.isFinite(v) ? v.toFixed(digits) : '–';
}

// The axle positions of the detail view's default coach (26.4 m, two bogies) hold for 4
// axles; other trains get uniform axle spacing over the same vehicle length.
const DEFAULT_AXLES = 4;
const TRAIN_MAX_VEHICLES = 100; // the train member's limits (docs/api.md)
const TRAIN_MAX_AXLES = 16;

function jointState(j, s, notes) {
  s.type = j.type;
  s.gap_mm = j.gap_mm;
  if (j.type === 'profile') {
    const p = j.profile || {};
    const xs = Array.isArray(p.x_m) ? p.x_m : [];
    s.profile_csv = `x_m,dip_mm\n${xs.map((x, i) => `${x},${p.dip_mm[i]}`).join('\n')}\n`;
  } else {
    const h = Number(j.height_difference_mm);
    s.h_mm = Math.abs(h);
    s.step = h < 0 ? 'down' : 'up';
  }
  if (j.type === 'dipped') {
    if (j.dip_angle_mrad !== undefined) {
      s.dip_by = 'angle';
      s.dip_angle_mrad = j.dip_angle_mrad;
    } else {
      s.dip_by = 'depth';
      s.dip_depth_mm = j.dip_depth_mm;
    }
    s.dip_length_m = j.dip_length_m;
  }
  const known = new Set(['type', 'gap_mm', 'height_difference_mm', 'dip_depth_mm', 'dip_angle_mrad', 'dip_length_m', 'profile']);
  for (const k of Object.keys(j)) if (!known.has(k)) notes.push(`the joint's ${k}`);
}

const VEHICLE_KEYS = ['speed_kmh', 'static_load_kn', 'wheel_radius_m', 'unsprung_mass_kg', 'wheel_stiffness_n_per_m', 'wheel_damping_ns_per_m', 'hertz_constant_n_per_m1_5'];

function trackState(track, s, notes) {
  if (!track || typeof track !== 'object') return;
  if (typeof track.preset === 'string') {
    s.preset = track.preset;
    return;
  }
  s.preset = TRACK_PARAMETERS;
  for (const [group, fields] of Object.entries(track)) {
    if (group === 'receptance_fit') {
      notes.push("the track's own eq. (5) coefficients (receptance_fit): the detail view fits eq. (5) to the track parameters");
      continue;
    }
    for (const [field, v] of Object.entries(fields && typeof fields === 'object' && !Array.isArray(fields) ? fields : {})) {
      const f = TRACK_FIELDS.find(([, g, name]) => g === group && name === field);
      if (f) s[f[0]] = String(v);
      else notes.push(`the track's ${group}.${field}`);
    }
  }
}

function trainState(train, s, notes) {
  const vehicles = Number(train.vehicles);
  const axles = Number(train.axles_per_vehicle);
  if (!(vehicles >= 1 && vehicles <= TRAIN_MAX_VEHICLES && axles >= 1 && axles <= TRAIN_MAX_AXLES)) {
    s.train = false;
    notes.push(`the pass-by level of a train of ${vehicles} vehicles × ${axles} axles (the detail view takes up to ${TRAIN_MAX_VEHICLES} vehicles of ${TRAIN_MAX_AXLES} axles)`);
    return;
  }
  s.train = true;
  s.train_vehicles = vehicles;
  s.train_axles_per_vehicle = axles;
  if (axles !== DEFAULT_AXLES) {
    s.train_axle_positions_m = '';
    s.train_axle_spacing_m = String(Math.round((10 * DEFAULTS.train_length_m) / axles) / 10);
  }
}

// The detail view (index.html's form state) of one case of an inventory joint: c is an
// element of the joint's "cases" ({train: {id, vehicles, axles_per_vehicle}, request}),
// row its train row (the inventory's numbers). Returns {state, notes}: notes name what of
// the request the form cannot show (then the detail view's numbers may differ); the
// state's origin says where the case came from, with the notes, for the detail view.
export function caseState(c, row, jointId, sectionId) {
  const req = c.request || {};
  const s = { ...DEFAULTS };
  const notes = [];
  jointState(req.joint || {}, s, notes);
  const veh = req.vehicle || {};
  for (const k of VEHICLE_KEYS) if (veh[k] !== undefined) s[k] = typeof DEFAULTS[k] === 'number' ? Number(veh[k]) : String(veh[k]);
  trackState(req.track, s, notes);
  const rad = req.radiation || {};
  for (const k of ['track_type', 'wheel_roughness', 'rail_roughness']) if (rad[k] !== undefined) s[k] = String(rad[k]);
  const an = req.analysis || {};
  if (an.window_s !== undefined) s.window_s = Number(an.window_s);
  if (an.joint_spacing_m !== undefined) s.joint_spacing_m = Number(an.joint_spacing_m);
  if (Array.isArray(an.bands_hz)) [s.bands_lo, s.bands_hi] = an.bands_hz.map((b) => (b == null ? '' : String(b)));
  trainState(c.train || {}, s, notes);
  const ratio = row && Number.isFinite(row.peak_force_ratio) ? `; the inventory's peak / static load ${row.peak_force_ratio.toFixed(3)}` : '';
  const differs = notes.length ? ` Not shown here, so the numbers may differ: ${notes.join('; ')}.` : '';
  s.origin = `Joint ${jointId} of an inventory (section ${sectionId}, train ${c.train?.id ?? '?'} at ${s.speed_kmh} km/h${ratio}).${differs}`;
  return { state: s, notes };
}

// The URL of the detail view of that case, relative to the inventory page.
export function detailHref(state) {
  return `index.html#${encodeView({ state })}`;
}
