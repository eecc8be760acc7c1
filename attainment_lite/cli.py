"""Command line for the main jobs: one trial, a sweep, the committed data sets.

    attainment-lite trial --ice 1 --angle-deg 13.5 --kp 0.5 --ki 1e-5 --kd 0 --seed 0
    attainment-lite sweep --design sobol --n 400 --seed 0 --out trials.parquet [--store DIR]
                          [--n-jobs 2 | --scheduler tcp://host:8786]
    attainment-lite data sweep400 sweep2000       # regenerate committed data (make data)
    attainment-lite model [--out data/vae.pt]     # retrain the committed Beta-VAE (make model)
"""

from __future__ import annotations

import argparse
import json
import sys


def _trial(args) -> int:
    from .trial import run_trial

    result = run_trial(args.ice, args.angle_deg, args.kp, args.ki, args.kd, args.seed)
    print(json.dumps(result.to_dict(), indent=2))
    return 0


def _sweep(args) -> int:
    from . import designs, sweep
    from .provenance import write_provenance
    from .data import save_trials

    make = {"sobol": designs.sobol_design, "lhs": designs.lhs_design}[args.design]
    design = make(args.n, seed=args.seed, n_repeats=args.repeats)
    client = None
    if args.scheduler:
        from dask.distributed import Client

        client = Client(args.scheduler)
    try:
        trials = sweep.run_sweep(design, args.store, n_jobs=args.n_jobs, client=client)
    finally:
        if client is not None:
            client.close()
    save_trials(trials, args.out)
    write_provenance(args.out, generator="attainment-lite sweep", seed=args.seed,
                           arguments={"design": args.design, "n": args.n, "repeats": args.repeats})
    print(f"{len(trials)} trials -> {args.out}")
    return 0


def _data(args) -> int:
    from .datasets import DATASETS, make_dataset

    for name in args.names or list(DATASETS):
        path = make_dataset(name, n_jobs=args.n_jobs)
        print(f"{name} -> {path}")
    return 0


def _model(args) -> int:
    from .pretrained import train_pretrained

    path = train_pretrained(args.out)
    print(f"Beta-VAE -> {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="attainment-lite", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    t = sub.add_parser("trial", help="run one trial and print its result as JSON")
    t.add_argument("--ice", type=int, choices=(0, 1), required=True)
    t.add_argument("--angle-deg", type=float, required=True)
    for gain in ("kp", "ki", "kd"):
        t.add_argument(f"--{gain}", type=float, required=True)
    t.add_argument("--seed", type=int, default=0)
    t.set_defaults(func=_trial)

    s = sub.add_parser("sweep", help="run a space-filling design and save the trials table")
    s.add_argument("--design", choices=("sobol", "lhs"), default="sobol")
    s.add_argument("--n", type=int, required=True, help="number of points x")
    s.add_argument("--repeats", type=int, default=1, help="trials per point (different seeds)")
    s.add_argument("--seed", type=int, required=True)
    s.add_argument("--out", required=True, help="Parquet file to write")
    s.add_argument("--store", default=None, help="resumable store directory (a killed sweep resumes)")
    s.add_argument("--n-jobs", type=int, default=2, help="local worker processes")
    s.add_argument("--scheduler", default=None, help="dask.distributed scheduler address to run on")
    s.set_defaults(func=_sweep)

    d = sub.add_parser("data", help="regenerate committed data sets under data/")
    d.add_argument("names", nargs="*", help="data sets (default: all)")
    d.add_argument("--n-jobs", type=int, default=2)
    d.set_defaults(func=_data)

    m = sub.add_parser("model", help="retrain the committed Beta-VAE by its recipe (about 25 minutes on one CPU thread)")
    m.add_argument("--out", default=None, help="checkpoint to write (default: data/vae.pt)")
    m.set_defaults(func=_model)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
