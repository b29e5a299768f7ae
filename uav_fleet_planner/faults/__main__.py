"""``make faults``: run the fault campaign and print its table (see :mod:`.campaign`)."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from .campaign import run_campaign, table


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="make faults", description=__doc__.splitlines()[0])
    parser.add_argument("--time-scale", type=float, default=300.0, help="simulated s per wall s")
    parser.add_argument("--inject-after", type=float, default=3.0, help="wall s after the first take-off")
    parser.add_argument("--row-timeout", type=float, default=60.0, help="wall s a row may take after the fault")
    parser.add_argument("--rows", default="", help="run only the faults whose name contains one of these (comma-separated)")
    parser.add_argument("--out", default="out/faults", help="folder of the table and the nodes' logs")
    args = parser.parse_args(argv)
    t0, load0 = time.monotonic(), os.getloadavg()[0]
    out = Path(args.out)
    try:
        rows = run_campaign(args.time_scale, args.inject_after, args.row_timeout, args.rows, out / "logs")
    except KeyboardInterrupt:  # the row's nodes are stopped by then
        print("make faults: interrupted", file=sys.stderr)
        return 130
    except FileNotFoundError as e:  # an executable not installed
        print(f"make faults: {e}", file=sys.stderr)
        return 2
    text = table(rows)
    out.mkdir(parents=True, exist_ok=True)
    (out / "table.md").write_text(text + "\n")
    print()
    print(text)
    print(f"\n{len(rows)} rows in {time.monotonic() - t0:.0f} s wall at {args.time_scale:g}x; "
          f"load average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end; table in {out / 'table.md'}")
    return 1 if any(r.bad for r in rows if not r.note.startswith("not run")) else 0


if __name__ == "__main__":
    sys.exit(main())
