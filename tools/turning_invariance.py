"""Measure the turning LFB law's certificate by simulation: from starts on the boundary of the
planar certified set, turning on the spot at constant yaw rates, for both presets and both
variants of the law (twr.analysis.turning_region); prints the table docs/turning.md quotes.

Run: .venv/bin/python tools/turning_invariance.py [--quick]
"""

import argparse
import math
import time

import twr
from twr.analysis.turning_region import (
    invariance_table,
    largest_invariant_rate,
    planar_boundary_starts,
)
from twr.design import lfb_turning

RATES = (1.0, 2.0, 4.0, 8.0)
THETA_TILDE_DEG = 70.0
HORIZON_S = 4.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="two starts, two rates")
    parser.add_argument(
        "--bracket",
        nargs=2,
        type=float,
        metavar=("LOW", "HIGH"),
        help="instead of the table, narrow down the yaw rate (rad/s) past which the planar set "
        "is left, between LOW (not left) and HIGH (left)",
    )
    parser.add_argument("--robot", choices=("paper", "hobby"), default=None)
    parser.add_argument("--variant", choices=("turning", "planar"), default=None)
    args = parser.parse_args()
    rates, n = ((0.5, 2.0), 2) if args.quick else (RATES, 4)
    for name in (args.robot,) if args.robot else ("paper", "hobby"):
        params = twr.preset(name)
        for variant in (args.variant,) if args.variant else ("turning", "planar"):
            law = lfb_turning(params, math.radians(THETA_TILDE_DEG), variant=variant)
            starts = planar_boundary_starts(law, n)
            began = time.time()
            if args.bracket:
                bracket = largest_invariant_rate(law, starts, *args.bracket, t_final=HORIZON_S)
                print(name, variant, "left between", bracket, "rad/s", flush=True)
            else:
                for row in invariance_table(law, rates, starts, t_final=HORIZON_S):
                    print(name, variant, row, flush=True)
            print(f"# {name} {variant}: {time.time() - began:.0f} s", flush=True)


if __name__ == "__main__":
    main()
