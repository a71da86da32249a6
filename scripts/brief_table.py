"""The README's brief table: `imlove eval --compare` output on stdin, printed with the columns
pairs, fail, MIE(R), MIE(t) and RR% only, then the per-overlap-bin recall table unchanged."""
import sys

WIDTH = 28  # the method column of `imlove eval --compare`


def main():
    lines = sys.stdin.read().splitlines()
    cols = lines[0][WIDTH:].split()
    keep = ["pairs", "fail", "MIE(R)", "MIE(t)", "RR%"]
    widths = [6, 6, 9, 9, 7]
    for k, line in enumerate(lines):
        if line.startswith("RR% by overlap"):
            print("\n".join(lines[k:]))
            return
        row = dict(zip(cols, line[WIDTH:].split()))
        print(line[:WIDTH] + "".join(f"{row[c]:>{w}}" for c, w in zip(keep, widths)))


if __name__ == "__main__":
    main()
