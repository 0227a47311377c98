#!/bin/sh
# reproduce-figures.sh [BUILD_DIR] — recomputes the figures of Wu & Thompson (2003) that
# docs/model.md quotes, and prints one compact markdown table (or a few) per figure.
#
# Each docs/figures/figNN.json is one request of the v1 JSON contract (docs/api.md); it is
# run through the CLI, `BUILD_DIR/api/railimpact predict FILE`, exactly as a user would.
# Figs 6 and 11 are not API outputs: docs/figures/core_figures.c prints them from the core
# library (compiled here against BUILD_DIR/core/librailimpact.a).
#
# BUILD_DIR defaults to build-fig at the top of the repository. Make it with
#   cmake -S . -B build-fig -DCMAKE_BUILD_TYPE=Release
#   cmake --build build-fig -j2 --target railimpact_cli
# Needs python3 (standard library only) for the JSON -> table step. A docs script: the
# product and CI do not use it.
set -eu

ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-$ROOT/build-fig}
CLI=$BUILD/api/railimpact
LIB=$BUILD/core/librailimpact.a
FIGS=$ROOT/docs/figures

if [ ! -x "$CLI" ]; then
    echo "reproduce-figures: $CLI not found; build it first:" >&2
    echo "  cmake -S $ROOT -B $BUILD -DCMAKE_BUILD_TYPE=Release && cmake --build $BUILD -j2 --target railimpact_cli" >&2
    exit 2
fi
command -v python3 >/dev/null 2>&1 || { echo "reproduce-figures: python3 is required" >&2; exit 2; }

TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT HUP INT TERM

for f in "$FIGS"/fig*.json; do
    n=$(basename "$f" .json)
    "$CLI" predict "$f" >"$TMP/$n.out"
done

# Figs 6 and 11 and the physics radiation table from the core (the library is built with
# the CLI).
if [ -f "$LIB" ] && command -v cc >/dev/null 2>&1; then
    LIBS=$(pkg-config --libs lapacke fftw3 2>/dev/null || echo "-llapacke -lfftw3")
    cc -O2 -std=c11 -D_POSIX_C_SOURCE=200809L -I"$ROOT/core/include" "$FIGS/core_figures.c" \
        "$LIB" $LIBS -llapack -lblas -lpthread -lm -o "$TMP/core_figures"
    "$TMP/core_figures" fig06 >"$TMP/core_fig06.md"
    "$TMP/core_figures" fig11 >"$TMP/core_fig11.md"
    "$TMP/core_figures" radiation >"$TMP/core_radiation.md"
    "$TMP/core_figures" samplerate >"$TMP/core_samplerate.md"
else
    echo "reproduce-figures: $LIB or cc missing: Figs 6 and 11 skipped" >&2
fi

python3 - "$TMP" <<'EOF'
import json, math, os, sys

tmp = sys.argv[1]


def load(name):
    with open(os.path.join(tmp, name + ".out")) as fp:
        return json.load(fp)


def core(name):
    p = os.path.join(tmp, "core_" + name + ".md")
    if os.path.exists(p):
        with open(p) as fp:
            print(fp.read().rstrip() + "\n")


def table(head, rows):
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join("---:" for _ in head) + "|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print()


def f1(x):
    return "–" if x is None else "%.1f" % x


def f3(x):
    return "%.3f" % x


def hlab(h):
    return "h=0" if h == 0 else ("%+g" % h)


def slope(speeds, levels, lo=50.0, hi=200.0):
    """Least-squares n in L = n lg V + c over lo <= V <= hi km/h."""
    pts = [(math.log10(v), l) for v, l in zip(speeds, levels) if lo <= v <= hi and l is not None]
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    return sum((p[0] - mx) * (p[1] - my) for p in pts) / sxx


def interp(xs, ys, x):
    """Linear interpolation of ys (None = no value) at x; None in the gap."""
    for i in range(len(xs) - 1):
        if xs[i] <= x <= xs[i + 1]:
            if ys[i] is None or ys[i + 1] is None:
                return ys[i] if x == xs[i] else (ys[i + 1] if x == xs[i + 1] else None)
            t = 0.0 if xs[i + 1] == xs[i] else (x - xs[i]) / (xs[i + 1] - xs[i])
            return ys[i] + t * (ys[i + 1] - ys[i])
    return None


def by(cases, key):
    out = {}
    for c in cases:
        out.setdefault(c["parameters"][key], []).append(c)
    return out


def grid(cases, row_key, col_key, value):
    """{(row, col): value(case)} and the sorted-in-order row and column values."""
    rows, cols, val = [], [], {}
    for c in cases:
        r, k = c["parameters"][row_key], c["parameters"][col_key]
        if r not in rows:
            rows.append(r)
        if k not in cols:
            cols.append(k)
        val[(r, k)] = value(c)
    return rows, cols, val


def warn(d):
    for c in d["cases"]:
        for w in c.get("warnings", []):
            print("  warning %s: %s" % (c["parameters"], w))


m = load("fig07")["model"]
print("# Figures of Wu & Thompson (2003), recomputed\n")
print("Output of `scripts/reproduce-figures.sh` (railimpact %s, contract %s, solver rtol %g; "
      "Table 1 wheel and track, published eq. (5) coefficients, r = %g m).\n"
      % (m["version"], m["contract"], m["solver"]["rtol"], m["vehicle"]["wheel_radius_m"]))

# ---------------------------------------------------------------- Fig. 3
print("## Fig. 3: rail surface y and wheel-centre trajectory x_o (mm, positive down)\n")
d = load("fig03")
xs_q = [-0.5, -0.3, -0.1, -0.05, -0.02, -0.01, -0.0035, 0.0, 0.0035, 0.005, 0.01, 0.02,
        0.05, 0.1, 0.3, 0.5]
cols, rows = ["x m"], []
geo = []
for c in d["cases"]:
    g = c["geometry"]
    geo.append(g)
    dd = c["parameters"]["dip_depth_mm"]
    cols += ["y, %g mm dip" % dd, "x_o, %g mm dip" % dd]
for x in xs_q:
    r = ["%g" % x]
    for g in geo:
        r += [f3(v) if (v := interp(g["x_m"], g["rail_surface_mm"], x)) is not None else "gap",
              f3(interp(g["x_m"], g["wheel_centre_mm"], x))]
    rows.append(r)
table(cols, rows)
for c, g in zip(d["cases"], geo):
    dev = max(abs(xo - y) for x, y, xo in zip(g["x_m"], g["rail_surface_mm"], g["wheel_centre_mm"])
              if y is not None)
    print("%g mm dip: max |x_o - y| outside the gap = %.3f mm; x_o at the gap centre %.3f mm"
          % (c["parameters"]["dip_depth_mm"], dev, interp(g["x_m"], g["wheel_centre_mm"], 0.0)))
print()

# ---------------------------------------------------------------- Fig. 6
print("## Fig. 6: track receptance (eq. 5 vs Appendix A) and wheel receptance (eq. 6)\n")
fit = load("fig06")["model"]["track"]["receptance_fit"]
print("API model block (preset %s, origin %s): max error %.2f dB at %.0f Hz, rms %.2f dB, "
      "max phase error %.1f deg over %g-%g Hz\n"
      % (load("fig06")["model"]["track"]["preset"], fit["origin"], fit["max_error_db"],
         fit["max_error_at_hz"], fit["rms_error_db"], fit["max_phase_error_deg"],
         fit["band_hz"][0], fit["band_hz"][1]))
core("fig06")

# ---------------------------------------------------------------- Fig. 7
print("## Fig. 7: dipped joint, w = 7 mm, h = +1 mm, d = 10 mm over 0.5 m each side, W = 100 kN\n")
d = load("fig07")
W = d["model"]["vehicle"]["static_load_kn"]
rows = []
for c in d["cases"]:
    hist = c["history"]
    loss = c["contact_loss"]
    after = [iv for iv in loss if iv["start_s"] > c["peak_time_s"]]
    second = None
    if after:
        t_end = after[0]["end_s"]
        second = max(f for t, f in zip(hist["time_s"], hist["force_kn"]) if t > t_end) / W
    rows.append(["%g" % c["speed_kmh"], f3(c["peak_force_ratio"]),
                 "%.3f" % (1e3 * c["peak_time_s"]),
                 f3(c["min_force_kn"] / W),
                 ", ".join("[%.2f, %.2f]" % (1e3 * i["start_s"], 1e3 * i["end_s"]) for i in loss)
                 or "none",
                 "%d before, %d after" % (sum(1 for i in loss if i["start_s"] < c["peak_time_s"]),
                                          len(after)),
                 f3(second) if second is not None else "–",
                 "%.1f" % (1e3 * c["settled_time_s"])])
table(["km/h", "peak / W", "at ms", "min / W", "contact loss, ms", "losses vs impact",
       "2nd impact / W", "settled ms"], rows)
print("History (20 kHz grid, every 2.5 ms): f kN, wheel x_w and rail x_r displacement from "
      "static, excitation x_o, mm\n")
cols = ["t ms"]
for c in d["cases"]:
    v = "%g" % c["speed_kmh"]
    cols += ["f " + v, "x_w " + v, "x_r " + v, "x_o " + v]
rows = []
for k in range(-6, 15):
    t = 2.5e-3 * k
    r = ["%.1f" % (1e3 * t)]
    for c in d["cases"]:
        h = c["history"]
        i = min(range(len(h["time_s"])), key=lambda j: abs(h["time_s"][j] - t))
        r += ["%.1f" % h["force_kn"][i], f3(h["wheel_displacement_mm"][i]),
              f3(h["rail_displacement_mm"][i]), f3(h["excitation_mm"][i])]
    rows.append(r)
table(cols, rows)

# ---------------------------------------------------------------- Figs 8, 9
def peak_tables(name, title, split):
    d = load(name)
    print(title + "\n")
    groups = by(d["cases"], split) if split else {None: d["cases"]}
    for g, cs in groups.items():
        if g is not None:
            print("%s = %g mm\n" % (split, g))
        rows_, cols_, val = grid(cs, "speed_kmh", "height_difference_mm",
                                 lambda c: c["peak_force_ratio"])
        table(["km/h"] + [hlab(h) for h in cols_],
              [["%g" % v] + [f3(val[(v, h)]) for h in cols_] for v in rows_])
    warn(d)


peak_tables("fig08", "## Fig. 8: peak force / static load, dipped joints, w = 7 mm, dips over "
            "0.5 m each side (a, b: h >= 0 step-up; c, d: h < 0 step-down)", "dip_depth_mm")


def fig08_statements():
    """The statements docs/model.md makes about Fig. 8, measured (so they cannot drift)."""
    d = load("fig08")
    print("Fig. 8 statements (docs/model.md), measured on the table above:\n")
    for dd, cs in by(d["cases"], "dip_depth_mm").items():
        rows_, cols_, val = grid(cs, "speed_kmh", "height_difference_mm",
                                 lambda c: c["peak_force_ratio"])
        falls = []
        for h in cols_:
            for a, b in zip(rows_, rows_[1:]):
                if val[(b, h)] < val[(a, h)]:
                    falls.append("%s mm: %g -> %g km/h, %.3f -> %.3f"
                                 % (hlab(h), a, b, val[(a, h)], val[(b, h)]))
        print("* %g mm dip, peak vs speed: %s" % (
            dd, "rises at every step for every step height" if not falls
            else "falls at " + "; ".join(falls)))
        ref = [h for h in cols_ if h == 0][0]
        for sizes in ((1, 2), (3,)):
            dev = [(abs(val[(v, h)] / val[(v, ref)] - 1.0), v, h) for v in rows_ for h in cols_
                   if abs(h) in sizes]
            m = max(dev)
            print("* %g mm dip, steps of %s mm against h = 0: at most %.1f %% (%s mm at %g km/h)"
                  % (dd, " and ".join("±%g" % x for x in sizes), 100.0 * m[0], hlab(m[2]), m[1]))
        sym = [(abs(val[(v, h)] / val[(v, -h)] - 1.0), v, h) for v in rows_ for h in cols_ if h > 0]
        m = max(sym)
        print("* %g mm dip, step-up against step-down of the same size: within %.1f %% "
              "(largest %s mm at %g km/h)" % (dd, 100.0 * m[0], hlab(m[2]), m[1]))
        for a, b in ((100, 140), (140, 200)):
            for sign, lab in ((1, "step-up and h = 0"), (-1, "step-down")):
                hs = [h for h in cols_ if (h >= 0 if sign > 0 else h < 0)]
                rise = [val[(b, h)] - val[(a, h)] for h in hs]
                print("* %g mm dip, %s: the peak changes by %+.2f … %+.2f W from %g to %g km/h"
                      % (dd, lab, min(rise), max(rise), a, b))
        top = max(h for h in cols_)
        print("* %g mm dip, %s mm against h = 0: x%.2f at %g km/h, x%.2f at %g km/h\n"
              % (dd, hlab(top), val[(rows_[0], top)] / val[(rows_[0], ref)], rows_[0],
                 val[(rows_[-1], top)] / val[(rows_[-1], ref)], rows_[-1]))


def fig09_statements():
    """The statements docs/model.md makes about Fig. 9, measured (so they cannot drift)."""
    rows_, cols_, val = grid(load("fig09")["cases"], "speed_kmh", "height_difference_mm",
                             lambda c: c["peak_force_ratio"])
    dip = {(c["parameters"]["speed_kmh"], c["parameters"]["height_difference_mm"]):
           c["peak_force_ratio"] for c in load("fig08")["cases"]
           if c["parameters"]["dip_depth_mm"] == 5}
    print("Fig. 9 statements (docs/model.md), measured on the table above:\n")
    up = [abs(val[(v, h)] / dip[(v, h)] - 1.0) for v in rows_ for h in cols_
          if h > 0 and (v, h) in dip]
    print("* step-up against the 5 mm dip with the same step: within %.1f %%" % (100 * max(up)))
    down = [h for h in cols_ if h < 0]
    hi = [v for v in rows_ if v >= 50]
    for h in down:
        ch = max(abs(val[(v, h)] / val[(50, h)] - 1.0) for v in hi)
        print("* step-down %s mm: changes by at most %.1f %% from 50 to %g km/h"
              % (hlab(h), 100 * ch, hi[-1]))
    lv = [val[(v, h)] for v in hi for h in down]
    print("* step-down, the three sizes from 50 km/h: within %.2f-%.2f W, %.0f %% apart at most\n"
          % (min(lv), max(lv), 100 * (max(lv) / min(lv) - 1.0)))


fig08_statements()
peak_tables("fig09", "## Fig. 9: peak force / static load, flat joints, w = 7 mm", None)
fig09_statements()


# ---------------------------------------------------------------- Figs 10, 12
def band_index(bands, lo, hi):
    return [i for i, b in enumerate(bands) if lo <= b <= hi]


def spectrum_summary(c):
    b, L = c["bands_hz"], c["force_level_db"]
    pk = max(band_index(b, 100, 400), key=lambda i: L[i])
    tr = min(band_index(b, 315, 1000), key=lambda i: L[i])
    return b[pk], b[tr]


print("## Fig. 10: force spectra, one-third-octave bands, dB re 1 N (mean square over the "
      "window), w = 7 mm, |h| = 1 mm\n")
d = load("fig10")
rows = []
for c in d["cases"]:
    p = c["parameters"]
    pk, tr = spectrum_summary(c)
    b, L = c["bands_hz"], c["force_level_db"]
    fs = slope([bb * 1.0 for bb in b], L, 50, 10000)
    rows.append(["%g" % p["dip_depth_mm"], hlab(p["height_difference_mm"]), "%g" % c["speed_kmh"],
                 "%g" % pk, "%g" % tr, "%.1f" % fs,
                 "%.1f" % (10 * math.log10(sum(10 ** (l / 10) for l in L))),
                 "%.3f" % c["analysis_window_s"]])
table(["dip mm", "h mm", "km/h", "max band 100-400 Hz", "min band 315-1000 Hz",
       "slope dB/decade", "total dB", "window s"], rows)
for (dd, hh) in [(5, 1), (10, 1), (5, -1), (10, -1)]:
    cs = [c for c in d["cases"] if c["parameters"]["dip_depth_mm"] == dd
          and c["parameters"]["height_difference_mm"] == hh]
    print("Force level dB re 1 N, %g mm dip, h = %+g mm\n" % (dd, hh))
    table(["band Hz"] + ["%g km/h" % c["speed_kmh"] for c in cs],
          [["%g" % b] + [f1(c["force_level_db"][i]) for c in cs]
           for i, b in enumerate(cs[0]["bands_hz"])])
warn(d)

print("## Fig. 12: equivalent roughness (eq. 9, dB re 1 um) and sound power per wheel "
      "(dB re 1e-12 W, CNOSSOS model), 1 mm step-up\n")
d = load("fig12")
rows = []
for c in d["cases"]:
    b, R = c["bands_hz"], c["equivalent_roughness_db"]
    rows.append(["%g" % c["parameters"]["dip_depth_mm"], "%g" % c["speed_kmh"],
                 "%.1f" % slope([x * 1.0 for x in b], R, 50, 10000),
                 f1(c["sound_power_dba"]["wheel"]), f1(c["sound_power_dba"]["track"]),
                 f1(c["sound_power_dba"]["total"])])
table(["dip mm", "km/h", "L_R slope dB/decade", "L_WA wheel", "L_WA track", "L_WA total"], rows)
for dd, cs in by(d["cases"], "dip_depth_mm").items():
    print("%g mm dip: roughness L_R and total sound power L_W per band\n" % dd)
    table(["band Hz"] + ["L_R %g" % c["speed_kmh"] for c in cs]
          + ["L_W %g" % c["speed_kmh"] for c in cs],
          [["%g" % b] + [f1(c["equivalent_roughness_db"][i]) for c in cs]
           + [f1(c["sound_power_db"]["total"][i]) for c in cs]
           for i, b in enumerate(cs[0]["bands_hz"])])
warn(d)

# ---------------------------------------------------------------- Fig. 11
print("## Fig. 11: joint corrections C1, C1 C2 (eqs 10, 11)\n")
core("fig11")


# ---------------------------------------------------------------- Figs 13-16
def level_tables(name, title, split, value, rolling):
    d = load(name)
    print(title + "\n")
    groups = by(d["cases"], split) if split else {None: d["cases"]}
    for g, cs in groups.items():
        if g is not None:
            print("%s = %g\n" % (split, g))
        rows_, cols_, val = grid(cs, "speed_kmh", "height_difference_mm", value)
        roll = {c["speed_kmh"]: c["rolling_noise_dba"] for c in cs}
        head = ["km/h"] + [hlab(h) for h in cols_] + (["rolling"] if rolling else [])
        body = [["%g" % v] + [f1(val[(v, h)]) for h in cols_] + ([f1(roll[v])] if rolling else [])
                for v in rows_]
        body.append(["n in n lg V, 50-200"] + ["%.1f" % slope(rows_, [val[(v, h)] for v in rows_])
                                             for h in cols_]
                    + (["%.1f" % slope(rows_, [roll[v] for v in rows_])] if rolling else []))
        table(head, body)
        yield g, rows_, cols_, val, roll
    warn(d)


def total_dba(c):
    return c["sound_power_dba"]["total"]


def spread(xs):
    return "%+.1f … %+.1f" % (min(xs), max(xs))


for g, vs, hs, val, roll in level_tables(
        "fig13", "## Fig. 13: A-weighted sound power per wheel over 0.125 s, dB(A) re 1e-12 W, "
        "dipped joints, w = 7 mm (rolling: cast-iron wheel, rail E)", "dip_depth_mm", total_dba,
        True):
    if g == 5:
        print("5 mm dip: 0 -> 2 mm step-up adds %s dB (40-200 km/h)\n"
              % spread([val[(v, 2.0)] - val[(v, 0.0)] for v in vs]))
    else:
        print("10 mm dip: 0 -> 1 mm adds %s dB, 1 -> 2 mm adds %s dB; step-up vs step-down "
              "(1 mm, 2 mm): %s, %s dB; 50 -> 120 km/h %+.1f dB, 120 -> 200 km/h %+.1f dB\n"
              % (spread([val[(v, 1.0)] - val[(v, 0.0)] for v in vs]),
                 spread([val[(v, 2.0)] - val[(v, 1.0)] for v in vs]),
                 spread([val[(v, 1.0)] - val[(v, -1.0)] for v in vs]),
                 spread([val[(v, 2.0)] - val[(v, -2.0)] for v in vs]),
                 val[(120.0, 0.0)] - val[(50.0, 0.0)], val[(200.0, 0.0)] - val[(120.0, 0.0)]))

for _ in level_tables("fig14", "## Fig. 14: A-weighted sound power per wheel over 0.125 s, "
                      "dB(A), flat joints, w = 7 mm", None, total_dba, False):
    pass

print("## Fig. 15: A-weighted sound power per wheel over 0.125 s, dB(A), 1 mm step-up, "
      "w = 7 mm, 100 vs 50 kN\n")
d = load("fig15")
keys, val = [], {}
for c in d["cases"]:
    p = c["parameters"]
    k = (p["dip_depth_mm"], p["static_load_kn"])
    if k not in keys:
        keys.append(k)
    val[(c["speed_kmh"], k)] = total_dba(c)
speeds = sorted({c["speed_kmh"] for c in d["cases"]})
head = ["km/h"] + ["%g mm, %g kN" % k for k in keys] + ["50-100 kN, %g mm" % dd for dd in (10, 5)]
body = [["%g" % v] + [f1(val[(v, k)]) for k in keys]
        + ["%+.1f" % (val[(v, (dd, 50.0))] - val[(v, (dd, 100.0))]) for dd in (10.0, 5.0)]
        for v in speeds]
table(head, body)
warn(d)


def eq_dba(c):
    return c["equivalent_continuous_dba"]


for g, vs, hs, val, roll in level_tables(
        "fig16", "## Fig. 16: equivalent continuous A-weighted sound power per wheel, 18 m joint "
        "spacing, dB(A), dipped joints, w = 7 mm, with rolling noise", "dip_depth_mm", eq_dba,
        True):
    ex = [val[(v, h)] - roll[v] for v in vs for h in hs if v >= 50]
    print("%g mm dip: equivalent level minus rolling noise, 50-200 km/h, all steps: %s dB\n"
          % (g, spread(ex)))

# ---------------------------------------------------------------- radiation models
print("## Physics track radiation model against CNOSSOS-EU (docs/radiation.md §3)\n")
core("radiation")

# ---------------------------------------------------------------- P1 / P2 and Jenkins
print("## P1, P2 and the Jenkins et al. (1974) P2 (docs/forces.md)\n")
j = load("fig07")["cases"][0]["jenkins"]
print("Equivalent track of the published eq. (5) for M_u = 600 kg: M_t = %.1f kg, K_t = %.2f MN/m, "
      "C_t = %.1f kN s/m, P2 frequency f_2 = %.1f Hz, P2 low-pass at %.1f Hz.\n"
      % (j["track_mass_kg"], j["track_stiffness_n_per_m"] / 1e6, j["track_damping_ns_per_m"] / 1e3,
         j["p2_frequency_hz"], j["p2_lowpass_hz"]))


def p12_row(c, label):
    W = 100.0
    return label + ["%g" % c["speed_kmh"], "%.1f" % c["dip_angle_mrad"], "%.1f" % c["p1_force_kn"],
                    "%.2f" % (1e3 * c["p1_time_s"]), "%.1f" % c["p2_force_kn"],
                    "%.2f" % (1e3 * c["p2_time_s"]), "%.1f" % c["p2_jenkins_kn"],
                    "%.2f" % ((c["p2_force_kn"] - W) / (c["p2_jenkins_kn"] - W))
                    if c["p2_jenkins_kn"] > W else "–",
                    "yes" if c["contact_loss"] else "no"]


P12_HEAD = ["km/h", "2α mrad", "P1 kN", "t1 ms", "P2 kN", "t2 ms", "Jenkins P2 kN",
            "(P2-P0)/(Jenkins-P0)", "contact loss"]
print("### Over speed and dip angle: w = 7 mm, no step, dip length 0.5 m each side "
      "(docs/figures/fig_p2_jenkins.json)\n")
table(P12_HEAD, [p12_row(c, []) for c in load("fig_p2_jenkins")["cases"]])
print("### Fig. 7 joint (10 mm dip, h = +1 mm)\n")
table(P12_HEAD, [p12_row(c, []) for c in load("fig07")["cases"]])
print("### Fig. 8 joints (w = 7 mm, dips over 0.5 m), selected speeds\n")
table(["dip mm", "h mm"] + P12_HEAD,
      [p12_row(c, ["%g" % c["parameters"]["dip_depth_mm"], "%+g" % c["parameters"]["height_difference_mm"]])
       for c in load("fig08")["cases"] if c["speed_kmh"] in (40, 80, 120, 160, 200)])

# ---------------------------------------------------------------- pass-by
print("## Pass-by levels at 7.5 m, 1.2 m (docs/passby.md): 8 vehicles x 4 axles, 26.4 m, "
      "w = 7 mm, h = +1 mm, dips over 0.5 m (docs/figures/fig_passby.json)\n")
table(["dip mm", "km/h", "L_Aeq,Tp dB(A)", "without joint", "joint adds", "L_AFmax dB(A)",
       "without joint", "joint adds", "T_p s"],
      [["%g" % c["parameters"]["dip_depth_mm"], "%g" % c["speed_kmh"],
        f1(c["pass_by"]["laeq_tp_dba"]), f1(c["pass_by"]["laeq_tp_dba_without_joint"]),
        "%+.1f" % (c["pass_by"]["laeq_tp_dba"] - c["pass_by"]["laeq_tp_dba_without_joint"]),
        f1(c["pass_by"]["lafmax_dba"]), f1(c["pass_by"]["lafmax_dba_without_joint"]),
        "%+.1f" % (c["pass_by"]["lafmax_dba"] - c["pass_by"]["lafmax_dba_without_joint"]),
        "%.2f" % c["pass_by"]["pass_by_time_s"]] for c in load("fig_passby")["cases"]])

# ---------------------------------------------------------------- sample rate (spectrum.md §3)
print("## Sample rate of the force record and the band levels (docs/spectrum.md §3)\n")
core("samplerate")
EOF
