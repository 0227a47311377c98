// unit.test.mjs — the dashboard's pure modules (dashboard/js/model.js, export.js,
// inventory-model.js) in node:
// request building per joint type and track form, JSON-pointer → field mapping, server
// messages in the form's words, URL round trip of a view, profile CSV parsing (decimal
// commas), the impact span the time plots open on, run colours and the CSV exports; the
// inventory page's detail view of a case (the same request back), line layout and strip
// chart series.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { DEFAULTS, PROFILE_EXAMPLE, TRACK_PARAMETERS, assignColours, buildRequest, decodeView, encodeView, fieldForPointer, impactSpan, inWords, normalise, parseProfileCsv, pointerWords, sweepSpeeds } from '../../dashboard/js/model.js';
import { contactLossTotal, historyCsv, spectraCsv, summaryCsv } from '../../dashboard/js/export.js';
import { caseState, detailHref, lineLayout, sectionLabel, stripSeries, worstTrain } from '../../dashboard/js/inventory-model.js';

test('the default request is the Fig. 7 joint at 80 km/h and 100 kN', () => {
  const r = buildRequest(DEFAULTS, { history: true, geometry: true, radiation: false });
  assert.deepEqual(r.joint, { type: 'dipped', gap_mm: 7, height_difference_mm: 1, dip_depth_mm: 10, dip_length_m: 0.5 });
  assert.equal(r.vehicle.speed_kmh, 80);
  assert.equal(r.vehicle.static_load_kn, 100);
  assert.equal(r.vehicle.speeds_kmh, undefined);
  assert.deepEqual(r.output, { history: true, geometry: true });
  assert.equal(r.radiation, undefined);
});

test('a step-down is a negative height difference; a flat joint sends no dip', () => {
  const r = buildRequest(normalise({ ...DEFAULTS, type: 'flat', step: 'down', h_mm: '2' }));
  assert.deepEqual(r.joint, { type: 'flat', gap_mm: 7, height_difference_mm: -2 });
});

test('a profile joint sends the parsed points and the gap, no height difference', () => {
  const csv = 'x_m,dip_mm\n-0.5, 0\n-0.01;3 # note\n0.01\t2.5\n0.5 0\n';
  const r = buildRequest(normalise({ ...DEFAULTS, type: 'profile', profile_csv: csv }));
  assert.deepEqual(r.joint, { type: 'profile', gap_mm: 7, profile: { x_m: [-0.5, -0.01, 0.01, 0.5], dip_mm: [0, 3, 2.5, 0] } });
});

test('a bad profile line is reported with its line number', () => {
  assert.throws(() => parseProfileCsv('0,1\n0.1,abc\n'), /line 2/);
  assert.throws(() => parseProfileCsv('0,1\n'), /at least two/);
});

test('a blank required number is sent as null so the server names the field', () => {
  const r = buildRequest(normalise({ ...DEFAULTS, gap_mm: '' }));
  assert.equal(r.joint.gap_mm, null);
});

test('the sweep lists from..to by step, inclusive', () => {
  assert.deepEqual(sweepSpeeds(normalise({ sweep_from: 20, sweep_to: 200, sweep_step: 20 })), [20, 40, 60, 80, 100, 120, 140, 160, 180, 200]);
  assert.deepEqual(sweepSpeeds(normalise({ sweep_from: 0.1, sweep_to: 0.3, sweep_step: 0.1 })), [0.1, 0.2, 0.3]);
  assert.deepEqual(sweepSpeeds(normalise({ sweep_from: 50, sweep_to: 10, sweep_step: 5 })), []);
  const r = buildRequest(DEFAULTS, { speeds: [40, 80] });
  assert.deepEqual(r.vehicle.speeds_kmh, [40, 80]);
  assert.equal(r.vehicle.speed_kmh, undefined);
});

test('problem pointers map to the field that shows them', () => {
  assert.equal(fieldForPointer('/joint/gap_mm'), 'gap_mm');
  assert.equal(fieldForPointer('/joint/height_difference_mm'), 'h_mm');
  assert.equal(fieldForPointer('/vehicle/speeds_kmh/3'), 'sweep_from');
  assert.equal(fieldForPointer('/sweep/speed_kmh/0'), 'sweep_from');
  assert.equal(fieldForPointer('/joint/profile/x_m/12'), 'profile_csv');
  assert.equal(fieldForPointer('/track/preset'), 'preset');
  assert.equal(fieldForPointer('/joint/gap_mmx'), null);
  assert.equal(fieldForPointer(''), null);
});

test('a view round-trips through the URL fragment; the default view is empty', () => {
  assert.equal(encodeView({ state: DEFAULTS, pins: [] }), '');
  const s = normalise({ ...DEFAULTS, gap_mm: 12, sweep: false, type: 'flat' });
  const pin = normalise({ ...DEFAULTS, static_load_kn: 50 });
  const v = decodeView('#' + encodeView({ state: s, pins: [pin] }));
  assert.deepEqual(v.state, s);
  assert.deepEqual(v.pins, [pin]);
  assert.equal(v.empty, false);
  assert.equal(decodeView('#pin=%7Bbroken').pins.length, 0);
});

test('CSV exports: one row per case, empty cells for absent noise fields, quoted labels', () => {
  const cases = [
    { speed_kmh: 80, peak_force_kn: 243.1, peak_force_ratio: 2.431, contact_loss: [{ start_s: 0.1, end_s: 0.1025 }],
      history: { time_s: [0, 0.001], force_kn: [100, 101], wheel_displacement_mm: [0, 0.1], rail_displacement_mm: [0, 0.2], excitation_mm: [0, 0.3] },
      bands_hz: [50, 63], force_level_db: [150, 148], sound_power_db: { wheel: [80, 81], total: [90, 91] } },
    { speed_kmh: 160, peak_force_kn: 300, peak_force_ratio: 3 },
  ];
  const runs = [{ label: 'a, "b"', cases }];
  const sum = summaryCsv(runs).trim().split('\n');
  assert.equal(sum.length, 3);
  assert.ok(sum[1].startsWith('"a, ""b""",80,243.1,2.431,'));
  assert.ok(Math.abs(contactLossTotal(cases[0]) - 0.0025) < 1e-12);
  assert.ok(sum[2].endsWith(',,,,,'), sum[2]);
  const hist = historyCsv(runs).trim().split('\n');
  assert.equal(hist.length, 3);
  assert.equal(hist[2], '"a, ""b""",80,0.001,101,0.1,0.2,0.3');
  const spec = spectraCsv(runs).trim().split('\n');
  assert.equal(spec[0], 'run,speed_kmh,band_hz,force_level_db,equivalent_roughness_db,sound_power_db_wheel,sound_power_db_total');
  assert.equal(spec[2], '"a, ""b""",80,63,148,,81,91');
});

test('a second sweep axis moves its field from the joint into "sweep"', () => {
  const s = normalise({ ...DEFAULTS, family_field: 'height_difference_mm', family_values: '0, 1 2;-1' });
  const r = buildRequest(s, { speeds: [50, 100], family: true });
  assert.deepEqual(r.sweep, { height_difference_mm: [0, 1, 2, -1] });
  assert.equal(r.joint.height_difference_mm, undefined);
  assert.equal(r.joint.dip_depth_mm, 10);
  const load = buildRequest(normalise({ ...DEFAULTS, family_field: 'static_load_kn', family_values: '50,100' }), { family: true });
  assert.deepEqual(load.sweep, { static_load_kn: [50, 100] });
  assert.equal(load.vehicle.static_load_kn, undefined);
  assert.equal(buildRequest(s).sweep, undefined); // the detail request has no second axis
  assert.throws(() => buildRequest(normalise({ ...s, family_values: '1, x' }), { family: true }), /"x" is not a number/);
  assert.equal(fieldForPointer('/sweep/dip_depth_mm'), 'family_values');
  assert.equal(fieldForPointer('/sweep/speeds_kmh/2'), 'sweep_from');
});

test('swept parameters become summary columns', () => {
  const runs = [{ label: 'r', cases: [{ speed_kmh: 50, parameters: { speed_kmh: 50, height_difference_mm: 2 }, peak_force_ratio: 1.5 }] }];
  const [head, row] = summaryCsv(runs).trim().split('\n');
  assert.ok(head.startsWith('run,speed_kmh,height_difference_mm,peak_force_kn,peak_force_ratio'), head);
  assert.ok(row.startsWith('r,50,2,,1.5'), row);
});

test('analysis bands are sent as [lo, hi] only when given', () => {
  assert.equal(buildRequest(DEFAULTS).analysis.bands_hz, undefined);
  assert.deepEqual(buildRequest(normalise({ ...DEFAULTS, bands_lo: '50', bands_hi: '5000' })).analysis.bands_hz, [50, 5000]);
  assert.deepEqual(buildRequest(normalise({ ...DEFAULTS, bands_lo: '100' })).analysis.bands_hz, [100, null]);
  assert.equal(fieldForPointer('/analysis/bands_hz/1'), 'bands_lo');
  const r = buildRequest(normalise({ ...DEFAULTS, wheel_diameter_mm: '840', wheel_roughness: 'disc' }));
  assert.deepEqual(r.radiation, { model: 'cnossos', wheel_diameter_mm: 840, wheel_roughness: 'disc' });
});

test('optional wheel-model numbers are sent only when typed, as numbers', () => {
  assert.equal(buildRequest(DEFAULTS).vehicle.wheel_stiffness_n_per_m, undefined);
  const r = buildRequest(normalise({ ...DEFAULTS, wheel_stiffness_n_per_m: ' 5e9 ', hertz_constant_n_per_m1_5: 'abc' }));
  assert.equal(r.vehicle.wheel_stiffness_n_per_m, 5e9);
  assert.equal(r.vehicle.hertz_constant_n_per_m1_5, 'abc'); // the server names the field
  assert.equal(fieldForPointer('/vehicle/hertz_constant_n_per_m1_5'), 'hertz_constant_n_per_m1_5');
});

test('a profile with decimal commas and ";" or tab columns reads as the same numbers', () => {
  const want = { x_m: [-0.5, -0.25, 0.25, 0.5], dip_mm: [0, 2.5, 2.2, 0] };
  assert.deepEqual(parseProfileCsv('x_m;dip_mm\n-0,50;0,0\n-0,25;2,5\n0,25;2,2\n0,50;0\n'), want);
  assert.deepEqual(parseProfileCsv('-0,50\t0,0\r\n-0,25\t2,5\r\n0,25\t2,2\r\n0,5\t0\r\n'), want);
  assert.deepEqual(parseProfileCsv('-0.50;0.0\n-0.25;2.5\n0.25;2.2\n0.5;0\n'), want); // ';' with decimal points
  assert.deepEqual(parseProfileCsv('-5,0e-1;0\n-0,25;2,5\n0,25;2,2\n0,5;0\n'), want);
  // the same numbers with commas as column separators are refused, not misread
  assert.throws(() => parseProfileCsv('-0,50 0,0\n-0,25 2,5\n'), /line 1 .*4 numbers.*decimal commas.*";"/);
  assert.throws(() => parseProfileCsv('-0,50,0,0\n'), /decimal commas/);
  assert.throws(() => parseProfileCsv('x;y\n-0,5;1,2,3\n0,5;1\n'), /line 2 .*"1,2,3" is not a number/);
  assert.throws(() => parseProfileCsv('0.1,0.2,0.3\n0.2,0.1\n'), /line 1 .*3 values/);
});

test('the example profile is a valid profile of the Fig. 7 joint: 2+ points each side, none in the 7 mm gap', () => {
  const p = parseProfileCsv(PROFILE_EXAMPLE);
  assert.equal(p.x_m.length, p.dip_mm.length);
  assert.ok(p.x_m.filter((x) => x < 0).length >= 2 && p.x_m.filter((x) => x > 0).length >= 2);
  assert.ok(p.x_m.every((x) => Math.abs(x) >= 0.0035));
  p.x_m.forEach((x, i) => i && assert.ok(x > p.x_m[i - 1], 'x increases'));
  // the paper's dip: d (1 - |x|/L)^2 with d = 10 mm, L = 0.5 m, the far rail 1 mm higher
  p.x_m.forEach((x, i) => assert.ok(Math.abs(p.dip_mm[i] - (10 * Math.max(0, 1 - Math.abs(x) / 0.5) ** 2 - (x > 0 ? 1 : 0))) <= 0.005));
  assert.deepEqual(buildRequest(normalise({ ...DEFAULTS, type: 'profile' })).joint.profile, p);
  assert.equal(encodeView({ state: normalise({ ...DEFAULTS, type: 'profile' }), pins: [] }), 'type=profile'); // the example stays out of the link
});

test('track parameters go into their groups; blank ones are left to Table 1', () => {
  const s = normalise({ ...DEFAULTS, preset: TRACK_PARAMETERS, pad_stiffness_n_per_m2: '1.2e9', ballast_loss_factor: ' 0.5', rail_area_moment_m4: '3e-5' });
  assert.deepEqual(buildRequest(s).track, { pad: { stiffness_n_per_m2: 1.2e9 }, ballast: { loss_factor: 0.5 }, rail: { area_moment_m4: 3e-5 } });
  assert.deepEqual(buildRequest(normalise({ ...DEFAULTS, preset: TRACK_PARAMETERS })).track, {});
  assert.deepEqual(buildRequest(normalise({ ...s, preset: 'table1' })).track, { preset: 'table1' }); // typed values stay out of a preset
  assert.equal(fieldForPointer('/track/pad/stiffness_n_per_m2'), 'pad_stiffness_n_per_m2');
  assert.equal(fieldForPointer('/track/sleeper/mass_kg_per_m'), 'sleeper_mass_kg_per_m');
  assert.equal(fieldForPointer('/track/receptance_fit'), 'preset');
  assert.equal(buildRequest(DEFAULTS, { receptance: true }).output.receptance, true);
  assert.equal(buildRequest(DEFAULTS).output.receptance, undefined);
});

test('server messages read in the form\'s words, pointers become field names', () => {
  assert.equal(inWords('/joint/gap_mm must be in [0, 100] mm (got -5)'), 'Gap width must be in [0, 100] mm (got -5)');
  assert.equal(inWords('/track/pad/stiffness_n_per_m2 must be in (1e5, 1e12] N/m^2'), 'Pad stiffness must be in (1e5, 1e12] N/m^2');
  assert.equal(pointerWords('/vehicle/speeds_kmh/3'), 'sweep speeds, value 4');
  assert.equal(pointerWords('/joint/profile/x_m/12'), 'profile x, value 13');
  assert.equal(pointerWords(''), 'the request');
  assert.equal(inWords('rolling_noise_dba covers only 50-6300 Hz at this speed'), 'Rolling noise covers only 50-6300 Hz at this speed');
  assert.equal(inWords('speed in km/h'), 'Speed in km/h'); // units keep their slash
  const pad = '/track/pad/stiffness_n_per_m2: pad stiffness k_p (N/m^2) must be finite';
  assert.equal(inWords(pad, { atField: true }), 'Pad stiffness k_p (N/m^2) must be finite'); // beside its field
  assert.equal(inWords(pad), 'Pad stiffness: pad stiffness k_p (N/m^2) must be finite');
  assert.equal(inWords('/joint/gap_mm must be in [0, 100] mm', { atField: true }), 'Gap width must be in [0, 100] mm');
});

test('the default view is quiet: its sweep starts at 40 km/h, where the 0.125 s window is not lengthened', () => {
  assert.deepEqual(sweepSpeeds(DEFAULTS), [40, 60, 80, 100, 120, 140, 160, 180, 200]);
  assert.equal(DEFAULTS.window_s, 0.125);
});

test('the time plots open on the impact: where |f - W| reaches 20 % of its maximum, padded', () => {
  // a 0.3 s record at 1 kHz, static 100 kN, a burst between 10 and 30 ms and small ripple after
  const t = Array.from({ length: 301 }, (_, i) => i / 1000 - 0.05);
  const f = t.map((x) => 100 + (x >= 0.01 && x <= 0.03 ? 200 * Math.sin((Math.PI * (x - 0.01)) / 0.02) : x > 0.1 ? 5 : 0));
  const [a, b] = impactSpan(t, f, 100);
  // 20 % of 200 kN: sin = 0.2 at 11.28 and 28.72 ms, so the samples at 12 and 28 ms; padded
  // by a quarter of those 16 ms on each side (the 5 kN ripple stays out)
  assert.ok(Math.abs(a - 0.008) < 1e-9, `start ${a}`);
  assert.ok(Math.abs(b - 0.032) < 1e-9, `end ${b}`);
  assert.equal(impactSpan(t, t.map(() => 100), 100), null);
  assert.deepEqual(impactSpan([0, 0.001, 0.002], [100, 300, 100], 100), [0, 0.002]); // kept within the record
});

test('colours: a pinned run keeps its colour, the next run gets a free one, families too', () => {
  const a = { families: 1 };
  assignColours([a], 10);
  assert.equal(a.colour, 0);
  const pin = a;
  const next = { ...a };
  assignColours([pin, next], 10);
  assert.equal(pin.colour, 0);
  assert.equal(next.colour, 1);
  const fam = { ...next, families: 3 };
  assignColours([pin, fam], 10);
  assert.deepEqual(fam.familyColours, [1, 2, 3]);
  const third = { families: 2 };
  assignColours([pin, fam, third], 10);
  const all = [pin.colour, ...fam.familyColours, ...third.familyColours];
  assert.equal(new Set(all).size, all.length, `colours ${all}`);
  assert.deepEqual(fam.familyColours, [1, 2, 3]); // unchanged by the newcomer
  const many = Array.from({ length: 12 }, () => ({ families: 1 }));
  assignColours(many, 10);
  assert.deepEqual(many.slice(0, 10).map((r) => r.colour), [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]);
});

test('the train for the pass-by level: axle positions of one vehicle, or a uniform spacing', () => {
  assert.deepEqual(buildRequest(DEFAULTS).train, { vehicles: 8, axles_per_vehicle: 4, length_m: 26.4, axle_positions_m: [3, 5.5, 20.9, 23.4] });
  const s = normalise({ ...DEFAULTS, train_axle_positions_m: '', train_axle_spacing_m: '2.5' });
  assert.deepEqual(buildRequest(s).train, { vehicles: 8, axles_per_vehicle: 4, length_m: 26.4, axle_spacing_m: 2.5 });
  assert.equal(buildRequest(normalise({ ...DEFAULTS, train: false })).train, undefined);
  assert.equal(buildRequest(DEFAULTS, { train: false }).train, undefined); // a server without pass-by
  assert.throws(() => buildRequest(normalise({ ...DEFAULTS, train_axle_positions_m: '3, x' })), (e) => e.fieldKey === 'train_axle_positions_m' && /"x" is not a number/.test(e.message));
  assert.throws(() => buildRequest(normalise({ ...DEFAULTS, type: 'profile', profile_csv: '0,1\n' })), (e) => e.fieldKey === 'profile_csv');
  assert.equal(fieldForPointer('/train/axle_positions_m/2'), 'train_axle_positions_m');
  assert.equal(inWords('/train/length_m must be > 0', { atField: true }), 'Vehicle length must be > 0');
});

test('the summary CSV carries P1, P2, Jenkins, the dip angle and the pass-by levels', () => {
  const c = { speed_kmh: 80, p1_force_kn: 408.4, p1_time_s: 0.00056, p2_force_kn: 190.2, p2_time_s: 0.0041, p2_jenkins_kn: 201.7, dip_angle_mrad: 40,
    pass_by: { laeq_tp_dba: 92.1, lafmax_dba: 95, laeq_tp_dba_without_joint: 88, lafmax_dba_without_joint: 89.1 } };
  const [head, row] = summaryCsv([{ label: 'r', cases: [c] }]).trim().split('\n');
  const cols = head.split(',');
  const cells = row.split(',');
  const at = (k) => Number(cells[cols.indexOf(k)]);
  assert.equal(at('p1_force_kn'), 408.4);
  assert.equal(at('p2_time_s'), 0.0041);
  assert.equal(at('p2_jenkins_kn'), 201.7);
  assert.equal(at('dip_angle_mrad'), 40);
  assert.equal(at('pass_by_laeq_tp_dba'), 92.1);
  assert.equal(at('pass_by_lafmax_dba_without_joint'), 89.1);
});

test('a dip given by its angle sends dip_angle_mrad instead of the depth; sweeping one drops the other', () => {
  const s = normalise({ ...DEFAULTS, dip_by: 'angle', dip_angle_mrad: '40' });
  assert.deepEqual(buildRequest(s).joint, { type: 'dipped', gap_mm: 7, height_difference_mm: 1, dip_angle_mrad: 40, dip_length_m: 0.5 });
  assert.equal(fieldForPointer('/joint/dip_angle_mrad'), 'dip_angle_mrad');
  const fam = buildRequest(normalise({ ...DEFAULTS, family_field: 'dip_angle_mrad', family_values: '20, 40' }), { family: true });
  assert.deepEqual(fam.sweep, { dip_angle_mrad: [20, 40] });
  assert.equal(fam.joint.dip_depth_mm, undefined);
  const depth = buildRequest(normalise({ ...s, family_field: 'dip_depth_mm', family_values: '5' }), { family: true });
  assert.equal(depth.joint.dip_angle_mrad, undefined);
  // the default angle is the default depth's: 2α = 4 d / L
  assert.equal(DEFAULTS.dip_angle_mrad, (4 * DEFAULTS.dip_depth_mm) / DEFAULTS.dip_length_m);
});

// ---------- the inventory page (dashboard/js/inventory-model.js) ----------

const IC = { id: 'ic', vehicles: 8, axles_per_vehicle: 4 };
const VEH = { static_load_kn: 75, unsprung_mass_kg: 600, wheel_radius_m: 0.46 };
// An inventory case's request as the library builds it (class template + joint).
const invRequest = (joint, extra = {}) => ({ vehicle: { ...VEH, speed_kmh: 160 }, output: { history: false }, analysis: {}, radiation: {}, joint, ...extra });
// The members of `want` that `got` carries, with their values (the page adds defaults).
const subset = (got, want) => Object.fromEntries(Object.keys(want).map((k) => [k, got[k]]));

test('a case of the inventory opens as a detail view that sends the same request', () => {
  const joints = [
    { type: 'dipped', gap_mm: 9, height_difference_mm: 1.5, dip_depth_mm: 8, dip_length_m: 0.5 },
    { type: 'dipped', gap_mm: 7, height_difference_mm: 1, dip_angle_mrad: 32, dip_length_m: 0.5 },
    { type: 'flat', gap_mm: 10, height_difference_mm: -2 },
    { type: 'profile', gap_mm: 7, profile: { x_m: [-0.5, -0.1, 0.1, 0.5], dip_mm: [0, 2.5, 1.5, 0] } },
  ];
  for (const joint of joints) {
    const req = invRequest(joint);
    const { state, notes } = caseState({ train: IC, request: req }, { peak_force_ratio: 5.8236 }, 'J3', 'S1');
    assert.deepEqual(notes, []);
    const back = buildRequest(state, { history: true });
    assert.deepEqual(back.joint, joint);
    assert.deepEqual(subset(back.vehicle, req.vehicle), req.vehicle);
    assert.deepEqual(back.track, { preset: 'wu-thompson-2003' }); // predict's default track
    assert.equal(back.train.vehicles, 8);
    assert.equal(back.train.axles_per_vehicle, 4);
    assert.match(state.origin, /^Joint J3 of an inventory \(section S1, train ic at 160 km\/h; the inventory's peak \/ static load 5\.824\)\.$/);
    // and through the link
    const view = decodeView(detailHref(state).replace(/^index\.html/, ''));
    assert.deepEqual(buildRequest(view.state, { history: true }), back);
  }
});

test('the section track, radiation and analysis of a case reach the detail view', () => {
  const track = { pad: { stiffness_n_per_m2: 1.2e9 }, sleeper: { mass_kg_per_m: 150 } };
  const req = invRequest({ type: 'flat', gap_mm: 5, height_difference_mm: 0.5 }, { track, radiation: { wheel_roughness: 'composite', rail_roughness: 'M', track_type: 'mono_block_sleeper_hard_pad' }, analysis: { window_s: 0.25, joint_spacing_m: 25, bands_hz: [100, 5000] } });
  const { state, notes } = caseState({ train: IC, request: req }, null, 'J5', 'S3');
  assert.deepEqual(notes, []);
  const back = buildRequest(state);
  assert.deepEqual(back.track, track);
  assert.deepEqual(subset(back.radiation, req.radiation), req.radiation);
  assert.deepEqual(back.analysis, req.analysis);
  assert.equal(caseState({ train: IC, request: invRequest(req.joint, { track: { preset: 'table1' } }) }).state.preset, 'table1');
});

test('what the detail view cannot show is said, and trains beyond its limits get no pass-by', () => {
  const req = invRequest({ type: 'flat', gap_mm: 5, height_difference_mm: 0.5 }, { track: { receptance_fit: { a: [1, 2, 3, 4], b: [1, 2, 3, 4] } } });
  const long = caseState({ train: { id: 'freight', vehicles: 300, axles_per_vehicle: 4 }, request: req }, null, 'J1', 'S1');
  assert.equal(long.state.train, false);
  assert.equal(long.notes.length, 2);
  assert.match(long.notes.join('\n'), /receptance_fit/);
  assert.match(long.notes.join('\n'), /300 vehicles/);
  assert.match(long.state.origin, /Not shown here, so the numbers may differ: /);
  const twoAxle = caseState({ train: { id: 'wagon', vehicles: 20, axles_per_vehicle: 2 }, request: invRequest({ type: 'flat', gap_mm: 5, height_difference_mm: 0.5 }) }).state;
  const t = buildRequest(twoAxle).train;
  assert.equal(t.axle_positions_m, undefined);
  assert.equal(t.axle_spacing_m, 13.2); // uniform over the 26.4 m vehicle
});

test('the line lays the sections end to end and puts each joint at its line chainage', () => {
  const layout = lineLayout([
    { section_id: 'S1', length_m: 1000, speed_kmh: 120, traffic: [{ train: 'ic', speed_kmh: 120 }] },
    { section_id: 'S2', length_m: 500, speed_kmh: 80, traffic: [] },
    { section_id: 'S3', length_m: 2000, speed_kmh: 160, traffic: [{ train: 'ic', speed_kmh: 160 }, { train: 'reg', speed_kmh: 140 }] },
  ]);
  assert.deepEqual(layout.map((s) => [s.id, s.start_m, s.end_m]), [['S1', 0, 1000], ['S2', 1000, 1500], ['S3', 1500, 3500]]);
  assert.deepEqual(layout.map(sectionLabel), ['S1 · 120 km/h', 'S2 · 80 km/h', 'S3 · 160 km/h (reg 140 km/h)']);
  const joints = [
    { joint_id: 'J4', section_id: 'S3', chainage_m: 50, peak_force_ratio_max: 8.4, excess_over_rolling_dba_max: 24.2 },
    { joint_id: 'J3', section_id: 'S1', chainage_m: 800, peak_force_ratio_max: 5.8, excess_over_rolling_dba_max: null },
    { joint_id: 'J9', section_id: 'S7', chainage_m: 5, peak_force_ratio_max: 1 },
  ];
  const s = stripSeries(joints, layout);
  assert.deepEqual(s.x, [800, 1550]);
  assert.deepEqual(s.joints.map((j) => j.joint_id), ['J3', 'J4']);
  assert.deepEqual(s.ratio, [5.8, 8.4]);
  assert.deepEqual(s.excess, [null, 24.2]);
  assert.deepEqual(s.missing.map((j) => j.joint_id), ['J9']);
});

test('a click on the strip chart opens the train with the highest peak force ratio', () => {
  assert.equal(worstTrain({ trains: [{ peak_force_ratio: 7.78 }, { peak_force_ratio: 8.43 }] }), 1);
  assert.equal(worstTrain({ trains: [{ peak_force_ratio: null }, { peak_force_ratio: 2 }] }), 1);
  assert.equal(worstTrain({ trains: [{ peak_force_ratio: 3 }, { peak_force_ratio: 3 }] }), 0);
  assert.equal(worstTrain({ trains: [] }), -1);
});
