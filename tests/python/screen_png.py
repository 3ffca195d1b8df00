#!/usr/bin/env python3
"""Renders a terminal screen captured with `tmux capture-pane -e -p` (text with SGR
colour escapes) into a PNG with OpenCV, one fixed cell per character (box-drawing
characters drawn as lines), for the pictures in docs/. Usage: screen_png.py IN.txt OUT.png
"""
import re
import sys

import cv2
import numpy as np

CW, CH = 9, 18
PALETTE = {0: (0, 0, 0), 1: (205, 49, 49), 2: (13, 188, 121), 3: (229, 229, 16),
           4: (36, 114, 200), 5: (188, 63, 188), 6: (17, 168, 205), 7: (229, 229, 229),
           9: (229, 229, 229)}
SGR = re.compile(r"\x1b\[([0-9;]*)m")


def cells(line):
    """(char, rgb, bold) per column."""
    out, fg, bold, pos = [], PALETTE[9], False, 0
    for m in SGR.finditer(line + "\x1b[m"):
        for ch in line[pos:m.start()]:
            out.append((ch, fg, bold))
        pos = m.end()
        codes = [int(c) for c in m.group(1).split(";") if c] or [0]
        i = 0
        while i < len(codes):
            c = codes[i]
            if c == 0:
                fg, bold = PALETTE[9], False
            elif c == 1:
                bold = True
            elif 30 <= c <= 37:
                fg = PALETTE[c - 30]
            elif c == 39:
                fg = PALETTE[9]
            elif c == 38 and i + 2 < len(codes) and codes[i + 1] == 5:
                fg = PALETTE.get(codes[i + 2] % 8, PALETTE[9])
                i += 2
            i += 1
    return out


def main():
    lines = open(sys.argv[1], encoding="utf-8").read().rstrip("\n").split("\n")
    rows = [cells(l) for l in lines]
    w = max(len(r) for r in rows) * CW + 2 * CW
    img = np.full((len(rows) * CH + 2 * CH, w, 3), 24, np.uint8)
    for y, row in enumerate(rows):
        for x, (ch, rgb, bold) in enumerate(row):
            x0, y0 = CW + x * CW, CH + y * CH
            col = tuple(int(v) for v in rgb[::-1])
            cx, cy = x0 + CW // 2, y0 + CH // 2
            if ch in "─━":
                cv2.line(img, (x0, cy), (x0 + CW, cy), col, 1)
            elif ch in "│┃":
                cv2.line(img, (cx, y0), (cx, y0 + CH), col, 1)
            elif ch in "┌┐└┘":
                h = (x0, cy) if ch in "┐┘" else (x0 + CW, cy)
                v = (cx, y0) if ch in "└┘" else (cx, y0 + CH)
                cv2.line(img, (cx, cy), h, col, 1)
                cv2.line(img, (cx, cy), v, col, 1)
            elif ch.strip():
                t = ch if ord(ch) < 128 else {"±": "+", "→": ">"}.get(ch, "?")
                cv2.putText(img, t, (x0, y0 + CH - 5), cv2.FONT_HERSHEY_PLAIN, 0.95, col,
                            2 if bold else 1, cv2.LINE_AA)
    cv2.imwrite(sys.argv[2], img)


if __name__ == "__main__":
    main()
