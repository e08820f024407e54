#!/usr/bin/env python3
"""PSNR against mapping wall time, as an SVG, from rgbds_mapping_curve tables.

    python3 tools/plot_quality_curve.py --out FILE.svg TABLE.txt [TABLE.txt ...]

Each table is the standard output of `rgbds_mapping_curve` (tools/quality_curve.sh writes them);
its file name (without .txt and a leading "quality_curve_") labels the curve. Only the Python standard library is used.
"""
import argparse
import math
import os
import sys

COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"]


def read_table(path):
    """(seconds, PSNR dB, iterations, Gaussians) rows of one table; the header lines are skipped."""
    rows = []
    with open(path) as table:
        for line in table:
            fields = line.split()
            if len(fields) < 5:
                continue
            try:
                seconds, iterations, gaussians = float(fields[0]), int(fields[1]), int(fields[2])
                psnr = float(fields[4])
            except ValueError:
                continue
            rows.append((seconds, psnr, iterations, gaussians))
    if not rows:
        sys.exit(f"plot_quality_curve.py: {path} holds no rgbds_mapping_curve rows")
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="SVG file to write")
    parser.add_argument("--title", default="Gaussian map PSNR (every-5) against mapping wall time, "
                        "ground-truth poses, 2 CPU cores")
    parser.add_argument("tables", nargs="+")
    arguments = parser.parse_args()
    curves = []
    for path in arguments.tables:
        name = os.path.splitext(os.path.basename(path))[0]
        if name.startswith("quality_curve_"):
            name = name[len("quality_curve_"):]
        curves.append((name, read_table(path)))

    width, height = 760, 430
    left, right, top, bottom = 64, 190, 40, 56
    max_seconds = max(row[0] for _, rows in curves for row in rows)
    psnrs = [row[1] for _, rows in curves for row in rows]
    low = math.floor(min(psnrs) / 2.0) * 2.0
    high = math.ceil(max(psnrs) / 2.0) * 2.0
    if high - low < 4.0:
        high = low + 4.0
    x_max = max(60.0, math.ceil(max_seconds / 60.0) * 60.0)

    def x(seconds):
        return left + (width - left - right) * seconds / x_max

    def y(psnr):
        return top + (height - top - bottom) * (high - psnr) / (high - low)

    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'font-family="sans-serif" font-size="12">',
           f'<rect width="{width}" height="{height}" fill="white"/>',
           f'<text x="{width / 2 - right / 2 + left / 2}" y="22" text-anchor="middle" '
           f'font-size="13">{arguments.title}</text>']
    step = 60.0 if x_max <= 600 else 120.0
    tick = 0.0
    while tick <= x_max + 1e-9:
        svg.append(f'<line x1="{x(tick):.1f}" y1="{top}" x2="{x(tick):.1f}" '
                   f'y2="{height - bottom}" stroke="#e5e5e5"/>')
        svg.append(f'<text x="{x(tick):.1f}" y="{height - bottom + 16}" '
                   f'text-anchor="middle">{tick:.0f}</text>')
        tick += step
    level = low
    while level <= high + 1e-9:
        svg.append(f'<line x1="{left}" y1="{y(level):.1f}" x2="{width - right}" '
                   f'y2="{y(level):.1f}" stroke="#e5e5e5"/>')
        svg.append(f'<text x="{left - 6}" y="{y(level) + 4:.1f}" '
                   f'text-anchor="end">{level:.0f}</text>')
        level += 2.0
    svg.append(f'<rect x="{left}" y="{top}" width="{width - left - right}" '
               f'height="{height - top - bottom}" fill="none" stroke="#444"/>')
    svg.append(f'<text x="{(left + width - right) / 2}" y="{height - 16}" '
               f'text-anchor="middle">mapping wall time (s)</text>')
    svg.append(f'<text x="16" y="{(top + height - bottom) / 2}" text-anchor="middle" '
               f'transform="rotate(-90 16 {(top + height - bottom) / 2})">PSNR (dB)</text>')
    for index, (name, rows) in enumerate(curves):
        colour = COLOURS[index % len(COLOURS)]
        points = " ".join(f"{x(s):.1f},{y(p):.1f}" for s, p, _, _ in rows)
        svg.append(f'<polyline points="{points}" fill="none" stroke="{colour}" '
                   f'stroke-width="2"/>')
        for s, p, iterations, gaussians in rows:
            svg.append(f'<circle cx="{x(s):.1f}" cy="{y(p):.1f}" r="3.5" fill="{colour}">'
                       f'<title>{name}: {p:.2f} dB at {s:.0f} s, {iterations} iterations, '
                       f'{gaussians} Gaussians</title></circle>')
        last = rows[-1]
        legend_y = top + 18 + 34 * index
        svg.append(f'<line x1="{width - right + 14}" y1="{legend_y}" x2="{width - right + 34}" '
                   f'y2="{legend_y}" stroke="{colour}" stroke-width="2"/>')
        svg.append(f'<text x="{width - right + 40}" y="{legend_y + 4}">{name}</text>')
        svg.append(f'<text x="{width - right + 40}" y="{legend_y + 18}" fill="#555">'
                   f'{last[1]:.2f} dB at {last[0]:.0f} s</text>')
    svg.append("</svg>")
    with open(arguments.out, "w") as output:
        output.write("\n".join(svg) + "\n")


if __name__ == "__main__":
    main()
