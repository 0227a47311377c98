#!/usr/bin/env python3
"""Plots the band spectra written by make_figures.c as SVG (no third-party modules).

usage: plot_svg.py DATA.dat TITLE OUT_PREFIX
DATA.dat rows: f_centre  L_F(50 80 120 200 km/h)  L_R(50 80 120 200 km/h)
Writes OUT_PREFIX_force.svg and OUT_PREFIX_roughness.svg."""
import math
import sys

SPEEDS = ["50 km/h", "80 km/h", "120 km/h", "200 km/h"]
DASH = ["2,3", "8,3,2,3", "6,4", ""]  # the paper's line styles: dotted, dash-dot, dashed, solid


def plot(rows, col0, ylabel, title, path):
    W, H, ml, mr, mt, mb = 640, 420, 70, 20, 40, 55
    xs = [math.log10(r[0]) for r in rows]
    ys = [v for r in rows for v in r[col0:col0 + 4]]
    x0, x1 = math.log10(40), math.log10(12500)
    y0 = 10 * math.floor(min(ys) / 10)
    y1 = 10 * math.ceil(max(ys) / 10)
    X = lambda x: ml + (x - x0) / (x1 - x0) * (W - ml - mr)
    Y = lambda y: H - mb - (y - y0) / (y1 - y0) * (H - mt - mb)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" '
           f'font-family="sans-serif" font-size="12">',
           f'<rect width="{W}" height="{H}" fill="white"/>',
           f'<text x="{W / 2}" y="22" text-anchor="middle" font-size="14">{title}</text>']
    for f in [50, 100, 200, 500, 1000, 2000, 5000, 10000]:
        x = X(math.log10(f))
        out.append(f'<line x1="{x:.1f}" y1="{mt}" x2="{x:.1f}" y2="{H - mb}" stroke="#ddd"/>')
        out.append(f'<text x="{x:.1f}" y="{H - mb + 16}" text-anchor="middle">{f}</text>')
    for y in range(int(y0), int(y1) + 1, 10):
        out.append(f'<line x1="{ml}" y1="{Y(y):.1f}" x2="{W - mr}" y2="{Y(y):.1f}" stroke="#ddd"/>')
        out.append(f'<text x="{ml - 6}" y="{Y(y) + 4:.1f}" text-anchor="end">{y}</text>')
    out.append(f'<rect x="{ml}" y="{mt}" width="{W - ml - mr}" height="{H - mt - mb}" '
               f'fill="none" stroke="black"/>')
    out.append(f'<text x="{W / 2}" y="{H - 12}" text-anchor="middle">'
               f'one-third-octave band centre frequency, Hz</text>')
    out.append(f'<text transform="translate(18,{H / 2}) rotate(-90)" text-anchor="middle">'
               f'{ylabel}</text>')
    for q in range(4):
        pts = " ".join(f"{X(x):.1f},{Y(r[col0 + q]):.1f}" for x, r in zip(xs, rows))
        out.append(f'<polyline points="{pts}" fill="none" stroke="black" stroke-width="1.5" '
                   f'stroke-dasharray="{DASH[q]}"/>')
        ly = mt + 16 + 16 * q
        out.append(f'<line x1="{W - mr - 130}" y1="{ly}" x2="{W - mr - 95}" y2="{ly}" '
                   f'stroke="black" stroke-width="1.5" stroke-dasharray="{DASH[q]}"/>')
        out.append(f'<text x="{W - mr - 88}" y="{ly + 4}">{SPEEDS[q]}</text>')
    out.append("</svg>")
    with open(path, "w") as fh:
        fh.write("\n".join(out) + "\n")


def main():
    data, title, prefix = sys.argv[1:4]
    rows = [list(map(float, line.split())) for line in open(data) if line.strip()]
    plot(rows, 1, "force level L_F, dB re 1 N", title + ": force", prefix + "_force.svg")
    plot(rows, 5, "equivalent roughness L_R, dB re 1 um", title + ": equivalent roughness",
         prefix + "_roughness.svg")


if __name__ == "__main__":
    main()
