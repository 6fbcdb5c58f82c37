"""Run the ablation of docs/reproduction.md: python experiments/ablation.py OUT_DIR [--workers N]."""

import argparse
import logging
import sys

from drake_duallqr.experiments.ablation import VARIANTS, run_ablation


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("out")
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--variants", nargs="*", default=list(VARIANTS), help="subset of: " + "; ".join(VARIANTS))
    args = p.parse_args()
    logging.getLogger("drake").setLevel(logging.ERROR)
    df = run_ablation(args.out, variants=args.variants, workers=args.workers)
    print((__import__("pathlib").Path(args.out) / "ablation.md").read_text())
    return 0 if len(df) else 1


if __name__ == "__main__":
    sys.exit(main())
