// export.js — CSV tables of a run's cases (pure functions, no DOM). Every table is "long"
// (one row per case, or per case and sample/band) so it opens in a spreadsheet as is.
// Absent fields (e.g. noise fields of a server without radiation) become empty cells.

function cell(v) {
  if (v === undefined || v === null) return '';
  if (typeof v === 'number') return Number.isFinite(v) ? String(v) : '';
  const s = String(v);
  return /[",\n\r]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s;
}

function table(header, rows) {
  return [header, ...rows].map((r) => r.map(cell).join(',')).join('\n') + '\n';
}

export function contactLossTotal(c) {
  const iv = Array.isArray(c.contact_loss) ? c.contact_loss : [];
  return iv.reduce((a, x) => a + (Number(x.end_s) - Number(x.start_s) || 0), 0);
}

const get = (o, path) => path.split('.').reduce((a, k) => (a == null ? undefined : a[k]), o);

export const SUMMARY_COLUMNS = [
  ['speed_kmh', 'speed_kmh'],
  ['peak_force_kn', 'peak_force_kn'],
  ['peak_force_ratio', 'peak_force_ratio'],
  ['peak_time_s', 'peak_time_s'],
  ['min_force_kn', 'min_force_kn'],
  ['contact_loss_s', (c) => contactLossTotal(c)],
  ['contact_loss_intervals', (c) => (Array.isArray(c.contact_loss) ? c.contact_loss.length : undefined)],
  ['sound_power_dba_wheel', 'sound_power_dba.wheel'],
  ['sound_power_dba_track', 'sound_power_dba.track'],
  ['sound_power_dba_total', 'sound_power_dba.total'],
  ['equivalent_continuous_dba', 'equivalent_continuous_dba'],
  ['rolling_noise_dba', 'rolling_noise_dba'],
  ['p1_force_kn', 'p1_force_kn'],
  ['p1_time_s', 'p1_time_s'],
  ['p2_force_kn', 'p2_force_kn'],
  ['p2_time_s', 'p2_time_s'],
  ['p2_jenkins_kn', 'p2_jenkins_kn'],
  ['dip_angle_mrad', 'dip_angle_mrad'],
  ['pass_by_laeq_tp_dba', 'pass_by.laeq_tp_dba'],
  ['pass_by_lafmax_dba', 'pass_by.lafmax_dba'],
  ['pass_by_laeq_tp_dba_without_joint', 'pass_by.laeq_tp_dba_without_joint'],
  ['pass_by_lafmax_dba_without_joint', 'pass_by.lafmax_dba_without_joint'],
];

// runs: [{label, cases}] → one row per case.
// Swept parameters other than the speed (a case's "parameters") become columns too.
export function summaryCsv(runs) {
  const params = new Set();
  for (const run of runs) for (const c of run.cases) Object.keys(c.parameters || {}).forEach((k) => k !== 'speed_kmh' && params.add(k));
  const plist = [...params];
  const header = ['run', ...SUMMARY_COLUMNS.slice(0, 1).map(([h]) => h), ...plist, ...SUMMARY_COLUMNS.slice(1).map(([h]) => h)];
  const val = (c, f) => (typeof f === 'function' ? f(c) : get(c, f));
  const rows = [];
  for (const run of runs) {
    for (const c of run.cases) {
      rows.push([run.label, c.speed_kmh, ...plist.map((k) => c.parameters?.[k]), ...SUMMARY_COLUMNS.slice(1).map(([, f]) => val(c, f))]);
    }
  }
  return table(header, rows);
}

const HISTORY = ['time_s', 'force_kn', 'wheel_displacement_mm', 'rail_displacement_mm', 'excitation_mm'];

export function historyCsv(runs) {
  const rows = [];
  for (const run of runs) {
    for (const c of run.cases) {
      const h = c.history;
      if (!h || !Array.isArray(h.time_s)) continue;
      for (let i = 0; i < h.time_s.length; i++) {
        rows.push([run.label, c.speed_kmh, ...HISTORY.map((k) => (Array.isArray(h[k]) ? h[k][i] : undefined))]);
      }
    }
  }
  return table(['run', 'speed_kmh', ...HISTORY], rows);
}

export function spectraCsv(runs) {
  const comps = new Set();
  for (const run of runs) for (const c of run.cases) Object.keys(c.sound_power_db || {}).forEach((k) => comps.add(k));
  const compList = [...comps];
  const header = ['run', 'speed_kmh', 'band_hz', 'force_level_db', 'equivalent_roughness_db',
    ...compList.map((k) => `sound_power_db_${k}`)];
  const rows = [];
  for (const run of runs) {
    for (const c of run.cases) {
      const bands = Array.isArray(c.bands_hz) ? c.bands_hz : [];
      bands.forEach((f, i) => {
        rows.push([run.label, c.speed_kmh, f, get(c, 'force_level_db')?.[i], get(c, 'equivalent_roughness_db')?.[i],
          ...compList.map((k) => c.sound_power_db?.[k]?.[i])]);
      });
    }
  }
  return table(header, rows);
}
