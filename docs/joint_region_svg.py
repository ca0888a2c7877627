#!/usr/bin/env python3
"""Draw a joint profile of two delays (`tdfilter fit --json` with two `--delay`s) as an SVG:
each cell of the grid shaded by `l(h, h2) - l_max`, the cells of the pair's 95 % region
(`l >= joint.region95`, model.md §9 "Several delays") outlined, the best pair marked.
Standard library only.

    python docs/joint_region_svg.py FIT.json FIG.svg [TITLE]
"""
import json
import sys


def main(src, dst, title=""):
    j = json.load(open(src))
    first = j["profiled"].split(",")
    second = first[1]
    h, h2 = j["joint"]["delays"], j["joint"]["delay2s" if second == "delay2" else second + "s"]
    ll = j["joint"]["loglik"]
    cut = j["joint"]["region95"]
    top = max(v for row in ll for v in row if v is not None)
    cw, ch, left, bottom, pad = 40, 16, 70, 50, 30
    width, height = left + cw * len(h) + pad + 130, pad + ch * len(h2) + bottom
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'font-family="sans-serif" font-size="11">',
           f'<text x="{left}" y="18" font-size="13">{title}</text>']

    def shade(v):
        if v is None:
            return "#ffffff"
        d = min(1.0, (top - v) / 12.0)          # 0 at the peak, 1 at 12 log-likelihood units
        g = int(40 + 215 * d)
        return f"rgb({g},{g},{min(255, g + 40)})"

    for i, row in enumerate(ll):
        y = pad + ch * (len(h2) - 1 - i)
        for k, v in enumerate(row):
            x = left + cw * k
            inside = v is not None and v >= cut
            out.append(f'<rect x="{x}" y="{y}" width="{cw}" height="{ch}" fill="{shade(v)}" '
                       f'stroke="{"#d62728" if inside else "#999"}" stroke-width="{2 if inside else 0.5}"/>')
            if v == top:
                out.append(f'<circle cx="{x + cw / 2}" cy="{y + ch / 2}" r="4" fill="#d62728"/>')
        out.append(f'<text x="{left - 6}" y="{y + ch - 4}" text-anchor="end">{h2[i]:g}</text>')
    for k, v in enumerate(h):
        out.append(f'<text x="{left + cw * k + cw / 2}" y="{pad + ch * len(h2) + 14}" '
                   f'text-anchor="middle">{v:g}</text>')
    out.append(f'<text x="{left + cw * len(h) / 2}" y="{pad + ch * len(h2) + 32}" '
               f'text-anchor="middle">{first[0]} (h)</text>')
    out.append(f'<text x="14" y="{pad + ch * len(h2) / 2}" transform="rotate(-90 14 '
               f'{pad + ch * len(h2) / 2})" text-anchor="middle">{second}</text>')
    lx = left + cw * len(h) + 16
    out.append(f'<rect x="{lx}" y="{pad}" width="14" height="10" fill="#fff" stroke="#d62728" stroke-width="2"/>')
    out.append(f'<text x="{lx + 20}" y="{pad + 9}">95 % region</text>')
    out.append(f'<circle cx="{lx + 7}" cy="{pad + 25}" r="4" fill="#d62728"/>')
    out.append(f'<text x="{lx + 20}" y="{pad + 29}">best pair</text>')
    out.append(f'<text x="{lx}" y="{pad + 50}">shade: l - l_max,</text>')
    out.append(f'<text x="{lx}" y="{pad + 64}">0 (dark) to -12</text>')
    out.append("</svg>")
    open(dst, "w").write("\n".join(out) + "\n")


if __name__ == "__main__":
    main(*sys.argv[1:])
