"""Command line for the main jobs: one trial, a sweep, the committed data sets.

    attainment-lite trial --ice 1 --angle-deg 13.5 --kp 0.5 --ki 1e-5 --kd 0 --seed 0
    attainment-lite sweep --design sobol --n 400 --seed 0 --out trials.parquet [--store DIR]
                          [--n-jobs 2 | --scheduler tcp://host:8786]
    attainment-lite sweep --adaptive --budget 100 [--eta 0.8] [--batch 2] [--acquisition global_sur]
                          [--angle-step 2.5] [--stop-f1 0.95] --seed 0 --out active.parquet [--store DIR]
    attainment-lite measure --twin "payload=25,control_latency=0.05" --n 150 --seed 7 --out measured.csv
    attainment-lite diagnose measured.csv [--json report.json] [--no-gain] [--no-time-check] [--no-replay]
                          [--design-n 256]
    attainment-lite next-trials measured.csv --k 4 [--angles 5,10,15,20,25] [--same-ice] [--confirm EFFECT=PHI] --out next.csv
    attainment-lite next-trials --start --k 8 --out first.csv
    attainment-lite fix --ice 1 --angle 13.5 --kp 0.05 --ki 1e-6 --kd 0 [--counterfactual angle_deg] [--verify 20]
    attainment-lite predict --image photo.png --kp 0.5 --ki 1e-5 --kd 0 [--ice threshold|probability]
                            [--method ridge|line] [--samples 64] [--json out.json]
    attainment-lite render --ice 1 --angle 13.5 --out ramp.png [--seed 0] [--size 64]   # a physical-domain picture
    attainment-lite data sweep400 sweep2000       # regenerate committed data (make data)
    attainment-lite model [--out data/vae.pt]     # retrain the committed Beta-VAE (make model)

A user error -- a value outside the space X, an output name that cannot be written, an
unknown data set, an unreachable scheduler -- is one line on stderr and exit status 2,
found before any work starts where it can be; ``--debug`` shows its traceback. Any
other exception is a bug and keeps its traceback. A command never replaces a file it
writes unless given ``--force`` (as ``cp -i`` asks first), and never a read-only one;
it writes last, after every check, so a refused result leaves the old file as it was.
"""

from __future__ import annotations

# Each command imports the science it needs when it runs: importing them all costs about
# 3 s (measured), which `--help` and a mistyped argument (exit 2 in 0.1 s) should not pay.

import argparse
import json
import sys
import warnings

#: What a user's mistake raises (a bug raises anything else).
USER_ERRORS = (ValueError, OSError, RuntimeError)


def _check_axes(args, names, flags: dict | None = None) -> dict:
    """The values of ``names`` (axes of X) inside the space's limits, each named by its flag, before any work.

    A flag is ``--angle-deg`` for ``angle_deg`` unless ``flags`` names it otherwise (``--angle``).
    """
    from .space import X_AXES
    from .validation import check_real

    out = {}
    for name in names:
        spec, flag = X_AXES[name], (flags or {}).get(name, f"--{name.replace('_', '-')}")
        out[name] = check_real(getattr(args, name), flag, low=spec.low, high=spec.high, hint=spec.hint)
    return out


def _check_point(args) -> None:
    """The trial's x and seed inside the space's limits, before PyBullet starts."""
    from .validation import check_seed

    _check_axes(args, ("angle_deg", "kp", "ki", "kd"))
    check_seed(args.seed, "--seed")


def _trial(args) -> int:
    _check_point(args)
    from .sim.trial import run_trial

    result = run_trial(args.ice, args.angle_deg, args.kp, args.ki, args.kd, args.seed)
    print(json.dumps(result.to_dict(), indent=2))
    return 0


def _sweep(args) -> int:
    from .runs import designs, sweep
    from .runs.provenance import write_provenance
    from .trials_table import check_parquet_path, save_trials
    from .validation import check_n_jobs, count

    out = check_parquet_path(args.out, "--out", force=args.force)
    if not args.scheduler:
        check_n_jobs(args.n_jobs, "--n-jobs")
    store = sweep.SweepStore(args.store) if args.store else None
    if store is not None and store.path.exists() and not store.path.is_dir():
        raise ValueError(f"--store {store.path} is a file; a store is a folder")
    if args.adaptive:
        sampler = _check_adaptive(args)
    elif args.n is None:
        raise ValueError("--n is required (the number of points x), or use --adaptive --budget N")
    else:
        make = {"sobol": designs.sobol_design, "lhs": designs.lhs_design}[args.design]
        design = make(args.n, seed=args.seed, n_repeats=args.repeats)
    client = None
    if args.scheduler:
        from dask.distributed import Client

        try:
            client = Client(args.scheduler, timeout=args.connect_timeout_s)
        except (OSError, TimeoutError) as exc:
            raise ValueError(f"cannot reach the dask scheduler at {args.scheduler} within "
                             f"{args.connect_timeout_s:g} s ({type(exc).__name__}: {exc})") from None
    try:
        if args.adaptive:
            from .regions.active_sweep import active_sweep

            trials = active_sweep(sampler, args.budget, store=args.store, n_jobs=args.n_jobs, client=client)
        else:
            trials = sweep.run_sweep(design, store, n_jobs=args.n_jobs, client=client)
    finally:
        if client is not None:
            client.close()
    save_trials(trials, out)
    if args.adaptive:
        arguments = {"design": "adaptive", "budget": args.budget, **sampler.params()}
    else:
        arguments = {"design": args.design, "n": args.n, "repeats": args.repeats}
    write_provenance(out, generator="attainment-lite sweep", seed=args.seed, arguments=arguments)
    print(f"{count(len(trials), 'trial')} -> {out}")
    if args.adaptive and sampler.model_ is not None:
        last = sampler.history_.iloc[-1]
        why = "the stopping rule" if sampler.should_stop() else "the budget"
        print(f"stopped by {why}: the model's expected F1 of its region {{p̂ ≥ {sampler.eta:g}}} is "
              f"{last['expected_f1']:.3f}, its misclassified volume {last['misclassified_volume']:.3f} of X")
    return 0


#: The sampler's parameters as the adaptive sweep's flags name them.
_ADAPTIVE_FLAGS = {"eta": "--eta", "batch": "--batch", "n_start": "--start", "angle_step": "--angle-step",
                   "target_f1": "--stop-f1"}


def _check_adaptive(args):
    """The active sweep's settings, checked before any trial runs; its sampler."""
    from .regions.active import ActiveRegionSampler

    if args.n is not None:
        raise ValueError("--n sets a space-filling design's size; an adaptive sweep takes --budget instead")
    if args.budget is None:
        raise ValueError("--adaptive needs --budget N (the most trials to run)")
    if args.repeats != 1 or args.design != "sobol":
        raise ValueError("--repeats and --design apply to space-filling sweeps; an adaptive sweep picks its points")
    stop = None if args.stop_f1 == 0 else args.stop_f1
    try:
        sampler = ActiveRegionSampler(args.eta, acquisition=args.acquisition, batch=args.batch, n_start=args.start,
                                      angle_step=args.angle_step, target_f1=stop, seed=args.seed)
    except ValueError as exc:
        # The sampler's messages open with the parameter's name: say the flag instead.
        message = str(exc)
        name = message.split(" ", 1)[0]
        raise ValueError(_ADAPTIVE_FLAGS.get(name, name) + message[len(name):]) from None
    from .validation import check_positive_int

    check_positive_int(args.budget, "--budget", minimum=sampler.n_start, why=f"--start is {sampler.n_start}")
    return sampler


def _measure(args) -> int:
    from .runs.measured import check_measured_path, measure_twin, parse_effects, save_measured
    from .sim.effects import Twin
    from .validation import check_n_jobs, check_positive_int, check_seed, count

    out = check_measured_path(args.out, "--out", force=args.force)
    effects = parse_effects(args.twin)
    Twin(effects)  # names and values checked before any trial runs
    n = check_positive_int(args.n, "--n")
    seed = check_seed(args.seed, "--seed")
    n_jobs = check_n_jobs(args.n_jobs, "--n-jobs")
    table = measure_twin(effects, n, seed, n_jobs=n_jobs)
    save_measured(table, out)
    successes = int(table["success"].sum())
    print(f"{count(len(table), 'measured trial')} ({count(successes, 'success', 'successes')}) -> {out}")
    if successes in (0, len(table)):
        warnings.warn(f"every trial {'succeeded' if successes else 'failed'}: diagnose reads it, but cannot "
                      "measure the gain without both outcomes (next-trials can choose trials that add them)")
    return 0


def _diagnose(args) -> int:
    from .discrepancy.emulator import load_emulators
    from .discrepancy.explain import explain
    from .discrepancy.reasons import has_reasons, load_reason_model
    from .discrepancy.report import report_json, report_text
    from .discrepancy.detect import check_n_boot
    from .runs.measured import load_measured
    from .validation import check_n_jobs, check_output_path

    if args.json is not None:
        check_output_path(args.json, "--json", (".json",), force=args.force)
    if not 10 <= args.design_n <= 512:
        raise ValueError(f"--design-n must lie in [10, 512] (points of the emulators' design); got {args.design_n}")
    check_n_boot(args.n_boot, "--n-boot")
    check_n_jobs(args.n_jobs, "--n-jobs")
    # one outcome only is evidence too (30 successes where the simulator fails say it is wrong); only the
    # gain, which fits a model of the measured trials alone on a held-out split, needs both
    measured = load_measured(args.measured, both_outcomes=False)
    one_outcome = measured["success"].nunique() == 1
    emulators = load_emulators()
    reasons = load_reason_model() if has_reasons(measured) else None
    report = explain(measured, emulators, n_boot=args.n_boot, seed=args.seed, reasons=reasons,
                     check_times=args.time_check, replay=args.replay, n_jobs=args.n_jobs,
                     times_interval=args.times_interval)
    named = report["named"]
    if args.gain and named is not None and one_outcome:
        print(f"the gain is not measured: every measured trial {'succeeded' if measured['success'].iloc[0] else 'failed'}, "
              "and the held-out comparison needs both outcomes", file=sys.stderr)
    elif args.gain and named is not None:
        from .discrepancy.held_out import gain

        print(f"measuring the gain: re-simulating {args.design_n} trials with "
              f"{named if isinstance(named, str) else ' and '.join(named)} ...", file=sys.stderr)
        report["gain"] = gain(measured, emulators, named, n_design=args.design_n, seed=args.seed,
                              n_boot=args.n_boot, n_jobs=args.n_jobs, progress=True)
    print(report_text(report))
    if args.json is not None:
        from .atomic import atomic_write_text

        atomic_write_text(args.json, report_json(report))
    return 0


def _parse_angles(text: str | None):
    if text is None:
        return None
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"--angles must be comma-separated degrees such as 5,10,15; got {text!r}") from None


def _parse_confirm(text, emulators):
    """``--confirm EFFECT=PHI`` as (effect, φ) inside the effect's prior, or None."""
    if text is None:
        return None
    effect, sep, value = text.partition("=")
    try:
        phi = float(value)
    except ValueError:
        phi = None
    if not sep or phi is None or effect not in emulators.grids_:
        raise ValueError(f"--confirm must be EFFECT=PHI with EFFECT one of {', '.join(emulators.grids_)}; got {text!r}")
    low, high = emulators.prior(effect)
    if not low <= phi <= high:
        raise ValueError(f"--confirm: φ of {effect} must lie in [{low:g}, {high:g}]; got {phi:g}")
    return effect, phi


def _next_trials(args) -> int:
    from .discrepancy.design import LabConstraints, next_trials, start_trials
    from .runs.measured import check_measured_path, load_measured
    from .validation import check_positive_int, check_seed

    out = check_measured_path(args.out, "--out", force=args.force)
    k = check_positive_int(args.k, "--k")
    seed = check_seed(args.seed, "--seed")
    if (args.measured is None) == (not args.start):
        raise ValueError("give a measured file, or --start for a first batch with nothing measured (not both)")
    gains = {}
    for axis in ("kp", "ki", "kd"):
        limits = getattr(args, f"{axis}_limits")
        if limits is not None:
            try:
                gains[axis] = tuple(float(v) for v in limits.split(","))
            except ValueError:
                raise ValueError(f"--{axis}-limits must be LOW,HIGH; got {limits!r}") from None
    constraints = LabConstraints(angles=_parse_angles(args.angles), same_ice=args.same_ice, gains=gains)
    if args.start and args.confirm is not None:
        raise ValueError("--confirm needs the measured file whose name it confirms (not --start)")
    if args.start:
        table = start_trials(k, constraints=constraints, seed=seed)
        print(f"{len(table)} space-filling trials to start with (nothing measured yet)")
    else:
        from .discrepancy.emulator import load_emulators
        from .discrepancy.reasons import has_reasons, load_reason_model
        from .discrepancy.time_model import load_time_model

        measured = load_measured(args.measured, min_trials=1, both_outcomes=False)
        emulators = load_emulators()
        reasons = load_reason_model() if has_reasons(measured) else None
        print(f"choosing {k} trials among {args.pool} candidates ...", file=sys.stderr)
        table = next_trials(measured, emulators, k, constraints=constraints, reasons=reasons, seed=seed,
                            pool_n=check_positive_int(args.pool, "--pool"), progress=True,
                            confirm=_parse_confirm(args.confirm, emulators), times=load_time_model())
        probs = ", ".join(f"{c} {p:.2f}" for c, p in sorted(table.attrs["cause_probabilities"].items(),
                                                            key=lambda kv: -kv[1]))
        print(f"after {len(measured)} measured trials, P(cause): {probs}")
        print(f"expected information of the batch about the cause: {table.attrs['information']:.3f} nats "
              f"({table.attrs['information_success_only']:.3f} from success alone)")
        print(table.attrs["separating"])
    setups = table["setup"].nunique()
    print(f"{len(table)} trial{'s' if len(table) != 1 else ''} on {setups} set-up{'s' if setups != 1 else ''} -> {out}")
    _save_plan(table, out)
    return 0


def _save_plan(table, out) -> None:
    """The next trials as a file a lab fills in: x, set-up, expected information (no outcome columns yet)."""
    from .atomic import atomic_write, atomic_write_text

    if out.suffix.lower() == ".csv":
        atomic_write_text(out, table.to_csv(index_label="trial"))
    else:
        with atomic_write(out, "wb") as f:
            table.to_parquet(f)


def _fix(args) -> int:
    from .validation import check_n_jobs, check_positive_int

    # The angle and gains inside the space's limits, named as typed, before the model loads; ice may be
    # a continuous reading (with --ice-midpoint), which the fix itself checks.
    point = {"ice": args.ice, **_check_axes(args, ("angle_deg", "kp", "ki", "kd"), {"angle_deg": "--angle"})}
    if args.verify is not None:
        check_positive_int(args.verify, "--verify")
        check_n_jobs(args.n_jobs, "--n-jobs")
    from .fixes.fix import adaptive_fix, counterfactual_fix, verify
    from .regions.reference_model import REFERENCE_DATASET, reference_model

    model = reference_model(seed=args.seed)
    options = dict(eta=args.eta, reading=args.reading, confidence=args.confidence, method=args.method,
                   seed=args.seed, ice_midpoint=args.ice_midpoint)
    if args.counterfactual is None:
        fix = adaptive_fix(model, point, **options)
    else:
        fix = counterfactual_fix(model, point, free=tuple(args.counterfactual.split(",")), **options)
    print(f"model: the book's performance model (GP on {REFERENCE_DATASET})")
    print(fix.summary())
    print(fix.table().to_string())
    if args.verify is not None and fix.found:
        print(f"re-simulating the fix {args.verify} times ...", file=sys.stderr)
        print(verify(fix, n=args.verify, seed=args.seed, n_jobs=args.n_jobs, progress=True).summary())
    elif args.verify is not None:
        print("nothing to verify: no fix was found")
    return 0 if fix.found else 1


def _predict(args) -> int:
    from .validation import check_output_path, check_positive_int

    gains = _check_axes(args, ("kp", "ki", "kd"))  # before any model loads
    n_samples = check_positive_int(args.samples, "--samples")
    if args.json is not None:
        check_output_path(args.json, "--json", (".json",), force=args.force)
    from .mapping.predictor import CALIBRATION_K, default_predictor, read_image

    image, note = read_image(args.image)
    if note is not None:
        print(f"note: {note}", file=sys.stderr)
    predictor = default_predictor(method=args.method, ice=args.ice, n_samples=n_samples)
    row = predictor.predict(image, gains).iloc[0]
    eta = predictor.eta
    result = {
        "ice": int(row["ice"]), "ice_probability": float(row["ice_probability"]),
        "ice_value": float(row["ice_value"]), "angle_deg": float(row["angle_deg"]),
        "angle_interval_deg": [float(row["angle_low_deg"]), float(row["angle_high_deg"])],
        "p_hat": float(row["p_hat"]), "p_interval": [float(row["p_low"]), float(row["p_high"])],
        "in_region": bool(row["in_region"]), "gains": gains, "method": args.method, "ice_reading": args.ice,
        "note": note,
    }
    if "in_domain" in row.index:
        result.update(in_domain=bool(row["in_domain"]), domain_p=float(row["domain_p"]),
                      reconstruction_error=float(row["reconstruction_error"]))
    print(f"image: {args.image} (map: {args.method}, calibrated on {CALIBRATION_K} "
          f"labelled physical images)")
    print(f"ice: {result['ice']} (the ice line reads {result['ice_value']:.2f}, ice at >= 0.5; "
          f"P[ice | image] = {result['ice_probability']:.2f})")
    low, high = result["angle_interval_deg"]
    print(f"angle: {result['angle_deg']:.1f}° (90 % interval {low:.1f}–{high:.1f}°)")
    used = "P[ice | image]" if args.ice == "probability" else f"ice = {result['ice']}"
    print(f"p̂ = {result['p_hat']:.3f} with {used} (5–95 % over the angle's uncertainty: "
          f"{result['p_interval'][0]:.3f}–{result['p_interval'][1]:.3f})")
    where = "inside" if result["in_region"] else "outside"
    print(f"gains kp = {gains['kp']:g}, ki = {gains['ki']:g}, kd = {gains['kd']:g}: {where} the attainment "
          f"region (p̂ {'>=' if result['in_region'] else '<'} η = {eta:g})")
    if result.get("in_domain") is False:
        worst = float(predictor.novelty.scores_.max())
        warnings.warn(f"this image is unlike the {CALIBRATION_K} physical calibration images (the encoder "
                      f"reconstructs it with error {result['reconstruction_error']:.3f}, theirs at most {worst:.3f}; "
                      f"conformal p = {result['domain_p']:.2g}): the readings above may be meaningless")
    if args.json is not None:
        from .atomic import atomic_write_text

        atomic_write_text(args.json, json.dumps(result, indent=2) + "\n")
        print(f"-> {args.json}")
    return 0


def _render(args) -> int:
    from .runs.provenance import write_provenance
    from .validation import check_output_path, check_positive_int, check_seed

    out = check_output_path(args.out, "--out", (".png",), force=args.force)
    angle = _check_axes(args, ("angle_deg",), {"angle_deg": "--angle"})["angle_deg"]
    seed = check_seed(args.seed, "--seed")
    size = check_positive_int(args.size, "--size", minimum=32, why="the predictor reads 32 pixels a side or more")
    if size > 1024:
        raise ValueError(f"--size must be at most 1024 pixels; got {size}")
    from PIL import Image, PngImagePlugin

    from .atomic import atomic_write
    from .mapping.domain import render_physical

    image = render_physical(angle, args.ice, seed=seed, size=size)
    info = PngImagePlugin.PngInfo()
    truth = {"ice": args.ice, "angle_deg": angle, "seed": seed, "domain": "the book's physical domain"}
    info.add_text("attainment-lite", json.dumps(truth))
    with atomic_write(out, "wb") as fh:
        Image.fromarray(image).save(fh, format="PNG", pnginfo=info)
    write_provenance(out, generator="attainment-lite render", arguments={"ice": args.ice, "angle_deg": angle,
                                                                         "size": size}, seed=seed)
    print(f"{out}: the physical camera's picture of the ramp, ice = {args.ice}, angle {angle:g}° (seed {seed}), "
          f"{size}×{size} pixels; the truth is in {out.name}.provenance.json")
    return 0


def _data(args) -> int:
    from .runs.datasets import DATASETS, make_dataset

    names = args.names or list(DATASETS)
    unknown = [n for n in names if n not in DATASETS]
    if unknown:
        raise ValueError(f"unknown data set(s) {', '.join(map(repr, unknown))}; the committed ones are "
                         f"{', '.join(DATASETS)}")
    for name in names:
        path = make_dataset(name, n_jobs=args.n_jobs)
        print(f"{name} -> {path}")
    return 0


def _model(args) -> int:
    from .validation import check_output_path

    if args.out is not None:
        check_output_path(args.out, "--out", (".pt",))  # replaced by design: make model rewrites data/vae.pt
    from .features.pretrained import train_pretrained

    path = train_pretrained(args.out)
    print(f"Beta-VAE -> {path}")
    return 0


#: Every command that writes a file refuses one already there unless told, as ``cp -i`` or ``git`` do.
_FORCE_HELP = "replace the output file if it exists (a read-only file is never replaced)"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="attainment-lite", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true", help="show the traceback of a user error too")
    sub = parser.add_subparsers(dest="command", required=True)

    t = sub.add_parser("trial", help="run one trial and print its result as JSON")
    t.add_argument("--ice", type=int, choices=(0, 1), required=True)
    t.add_argument("--angle-deg", type=float, required=True)
    for gain in ("kp", "ki", "kd"):
        t.add_argument(f"--{gain}", type=float, required=True)
    t.add_argument("--seed", type=int, default=0)
    t.set_defaults(func=_trial)

    s = sub.add_parser("sweep", help="run a space-filling or an adaptive design and save the trials table")
    s.add_argument("--design", choices=("sobol", "lhs"), default="sobol")
    s.add_argument("--n", type=int, default=None, help="number of points x (space-filling designs)")
    s.add_argument("--repeats", type=int, default=1, help="trials per point (different seeds)")
    s.add_argument("--seed", type=int, required=True)
    s.add_argument("--out", required=True, help="Parquet file to write")
    s.add_argument("--store", default=None, help="resumable store directory (a killed sweep resumes)")
    s.add_argument("--force", action="store_true", help=_FORCE_HELP)
    s.add_argument("--n-jobs", type=int, default=2, help="local worker processes")
    s.add_argument("--scheduler", default=None, help="dask.distributed scheduler address to run on")
    s.add_argument("--connect-timeout-s", type=float, default=10.0, help="seconds to wait for the scheduler")
    a = s.add_argument_group("adaptive", "active sampling of the region {p ≥ eta} (attainment_lite.regions.active)")
    a.add_argument("--adaptive", action="store_true", help="choose each batch from the trials so far")
    a.add_argument("--budget", type=int, default=None, help="most trials to run")
    a.add_argument("--eta", type=float, default=0.8, help="the region's level (default 0.8)")
    a.add_argument("--batch", type=int, default=2, help="trials a proposal (default 2: the workers)")
    a.add_argument("--acquisition", choices=("straddle", "global_sur", "eavc"), default="global_sur",
                   help="the acquisition (default global_sur: in the bench the steadiest across eta = 0.5, 0.8 and "
                        "0.95, chosen after it ran; straddle was best at 0.8 only; see book/active.md)")
    a.add_argument("--start", type=int, default=20, help="Sobol trials before the first fit (default 20)")
    a.add_argument("--angle-step", type=float, default=None, help="ramp settings every this many degrees")
    a.add_argument("--stop-f1", type=float, default=0.95,
                   help="stop when the model's expected F1 of its region reaches this (0: run the whole budget)")
    s.set_defaults(func=_sweep)

    e = sub.add_parser("measure", help="a stand-in robot: run a twin with hidden effects, write a measured file")
    e.add_argument("--twin", default="nominal",
                   help="effects as name=value, comma-separated (e.g. 'payload=25,control_latency=0.05')")
    e.add_argument("--n", type=int, required=True, help="number of measured trials (a Sobol design)")
    e.add_argument("--seed", type=int, required=True)
    e.add_argument("--out", required=True, help="measured file to write (.csv, .parquet)")
    e.add_argument("--force", action="store_true", help=_FORCE_HELP)
    e.add_argument("--n-jobs", type=int, default=2, help="local worker processes")
    e.set_defaults(func=_measure)

    g = sub.add_parser("diagnose", help="what the simulator gets wrong on measured trials, and the named cause")
    g.add_argument("measured", help="measured trials (.csv, .parquet): ice, angle_deg, kp, ki, kd, success")
    g.add_argument("--json", default=None, help="also write the report as JSON to this file")
    g.add_argument("--force", action="store_true", help=_FORCE_HELP)
    g.add_argument("--n-boot", type=int, default=2000, help="bootstrap replicates of the tests")
    g.add_argument("--seed", type=int, default=0, help="seed of the bootstrap, the split and the fits")
    g.add_argument("--no-gain", dest="gain", action="store_false",
                   help="skip the extended model's held-out gain (it re-simulates --design-n trials)")
    g.add_argument("--design-n", type=int, default=256, help="trials re-simulated by the extended simulator")
    g.add_argument("--no-time-check", dest="time_check", action="store_false",
                   help="skip re-simulating a named effect at the measured successes to check their trial times")
    g.add_argument("--times-interval", action="store_true",
                   help="also read a named effect's φ from the successes' trial times, up to a speed factor "
                        "(re-simulates up to 40 successes seven times: five values of φ, and the two ends again)")
    g.add_argument("--no-replay", dest="replay", action="store_false",
                   help="skip replaying the measured points on the nominal simulator when the emulators see "
                        "nothing (an exact detection leg; one simulated trial per point, at most 200)")
    g.add_argument("--n-jobs", type=int, default=2, help="local worker processes of the re-simulation")
    g.set_defaults(func=_diagnose)

    nt = sub.add_parser("next-trials", help="the next physical trials that best tell the causes apart")
    nt.add_argument("measured", nargs="?", default=None, help="measured trials so far (.csv, .parquet)")
    nt.add_argument("--start", action="store_true", help="nothing measured yet: a space-filling first batch")
    nt.add_argument("--k", type=int, default=4, help="trials in the batch")
    nt.add_argument("--angles", default=None, help="the ramp's settings, degrees, e.g. 5,10,15,20,25")
    nt.add_argument("--same-ice", action="store_true", help="every trial of the batch on one ice set-up")
    for gain in ("kp", "ki", "kd"):
        nt.add_argument(f"--{gain}-limits", default=None, metavar="LOW,HIGH", help=f"limits of {gain}")
    nt.add_argument("--pool", type=int, default=256, help="candidate points the batch is chosen from")
    nt.add_argument("--confirm", default=None, metavar="EFFECT=PHI",
                    help="a name whose trial-time check could not decide: choose trials where it predicts success")
    nt.add_argument("--seed", type=int, default=0)
    nt.add_argument("--out", required=True, help="file of the next trials to write (.csv, .parquet)")
    nt.add_argument("--force", action="store_true", help=_FORCE_HELP)
    nt.set_defaults(func=_next_trials)

    f = sub.add_parser("fix", help="the smallest change of x that the model predicts into the attainment region")
    f.add_argument("--ice", type=float, required=True, help="0 or 1 (a reading in between needs --ice-midpoint)")
    f.add_argument("--angle", "--angle-deg", dest="angle_deg", type=float, required=True, help="ramp angle, degrees")
    for gain in ("kp", "ki", "kd"):
        f.add_argument(f"--{gain}", type=float, required=True)
    f.add_argument("--counterfactual", default=None, choices=("angle_deg", "ice", "ice,angle_deg"),
                   help="move these features instead of the gains")
    f.add_argument("--method", default="optimise", choices=("optimise", "sis", "oracle"))
    f.add_argument("--eta", type=float, default=0.8, help="the region's threshold η")
    f.add_argument("--reading", default="mean", choices=("mean", "probabilistic"),
                   help="target p̂ ≥ η (mean) or P[p̂ > η] ≥ --confidence (probabilistic)")
    f.add_argument("--confidence", type=float, default=0.95)
    f.add_argument("--ice-midpoint", type=float, default=None, help="threshold of a continuous ice reading")
    f.add_argument("--verify", type=int, default=None, metavar="N", help="re-simulate the fix N times")
    f.add_argument("--seed", type=int, default=0, help="seed of the model fit, the search and the re-simulation")
    f.add_argument("--n-jobs", type=int, default=2, help="local worker processes of the re-simulation")
    f.set_defaults(func=_fix)

    p = sub.add_parser("predict", help="p̂ and the region's verdict from a physical camera image and the gains")
    p.add_argument("--image", required=True, help="RGB picture of the ramp (PNG, JPEG; square, resized to 64×64)")
    for gain in ("kp", "ki", "kd"):
        p.add_argument(f"--{gain}", type=float, required=True)
    p.add_argument("--ice", default="threshold", choices=("threshold", "probability"),
                   help="read ice as 0/1 (the ice line at 0.5) or as P[ice | image] mixing both predictions")
    p.add_argument("--method", default="ridge", choices=("ridge", "line"),
                   help="the angle's map: ridge on all latents, or the paper's line on the angle latent")
    p.add_argument("--samples", type=int, default=64, help="angles drawn around the mapped one (1: none)")
    p.add_argument("--json", default=None, help="also write the result as JSON to this file")
    p.add_argument("--force", action="store_true", help=_FORCE_HELP)
    p.set_defaults(func=_predict)

    r = sub.add_parser("render", help="draw a picture of the ramp as the book's physical camera sees it (for predict)")
    r.add_argument("--ice", type=int, choices=(0, 1), required=True)
    r.add_argument("--angle", "--angle-deg", dest="angle_deg", type=float, required=True, help="ramp angle, degrees")
    r.add_argument("--seed", type=int, default=0, help="seed of the scene's textures and the sensor's noise")
    r.add_argument("--size", type=int, default=64, help="pixels a side (default 64, what the encoder sees)")
    r.add_argument("--out", required=True, help="PNG file to write (the truth goes to its provenance sidecar)")
    r.add_argument("--force", action="store_true", help=_FORCE_HELP)
    r.set_defaults(func=_render)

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
    try:
        with warnings.catch_warnings():
            # a warning for the user (copied rows in a measured file) is one line, like an error
            warnings.showwarning = lambda message, category, *_a, **_k: print(
                f"attainment-lite {args.command}: warning: {message}", file=sys.stderr)
            return args.func(args)
    except USER_ERRORS as exc:
        if args.debug:
            raise
        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"attainment-lite {args.command}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"attainment-lite {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
