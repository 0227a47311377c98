// unit.test.mjs — the dashboard's pure modules (dashboard/js/model.js, export.js) in node:
// request building per joint type, JSON-pointer → field mapping, URL round trip of a view,
// profile CSV parsing and the CSV exports.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { DEFAULTS, buildRequest, decodeView, encodeView, fieldForPointer, normalise, parseProfileCsv, sweepSpeeds } from '../../dashboard/js/model.js';
import { contactLossTotal, historyCsv, spectraCsv, summaryCsv } from '../../dashboard/js/export.js';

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
