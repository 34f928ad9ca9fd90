"""``uavcoord sweep``: run a study's runs on Dask and write their rows as one Parquet file.

``uavcoord sweep STUDY.toml`` (or a built-in study's name) runs the study (:mod:`gcs.sweep_study`)
on a LocalCluster of one worker process per core, or on ``--scheduler tcp://HOST:8786``, or in
this process with ``--workers 0`` (:mod:`gcs.sweep_engine`); shows a progress bar; writes
``--out`` (default ``NAME.parquet``); prints the summary (:mod:`gcs.sweep_summary`). Run again
after an interruption, it resumes where it stopped. ``uavcoord sweep RESULTS.parquet`` prints
the summary of a results file; ``uavcoord sweep report RESULTS.parquet`` prints it and draws its
pictures as PNG files (:mod:`gcs.sweep_plots`). docs/sweeps.md describes the study files and the columns.
"""

from __future__ import annotations

import math
from pathlib import Path

from gcs.errors import UsageError
from gcs.sweep_builtin import BUILTIN_STUDIES


def add_arguments(parser) -> None:
    parser.add_argument("study", metavar="STUDY",
                        help=f"a study file (.toml), a built-in study ({', '.join(BUILTIN_STUDIES)}), "
                             "a results file (.parquet) to summarise, or 'report' followed by a results file")
    parser.add_argument("results", metavar="RESULTS", nargs="?", default=None,
                        help="with 'report': the results file (.parquet) to summarise and draw")
    parser.add_argument("--plots", default=None, metavar="DIR",
                        help="with 'report': where to write the PNG pictures (default: beside the results file)")
    parser.add_argument("--out", default=None, help="results file (default: the study's name + .parquet)")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:8786",
                        help="an existing Dask scheduler to run on (default: a LocalCluster on this machine)")
    parser.add_argument("--workers", type=int, default=None,
                        help="LocalCluster worker processes (default: one per core); 0 runs in this process")
    parser.add_argument("--batch", type=int, default=None, help="runs per task (default: chosen for the workers)")
    parser.add_argument("--timeout", type=float, default=None, metavar="S",
                        help="a run still running after S seconds is a failure row and the sweep goes on "
                             "(default 600; 0: no limit)")
    parser.add_argument("--fresh", action="store_true", help="discard the rows an earlier run left in --out")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _study(arg: str):
    from gcs.sweep_builtin import builtin_study
    from gcs.sweep_study import load_study

    path = Path(arg)
    if path.suffix == ".toml" or path.exists():
        return load_study(path)
    if arg in BUILTIN_STUDIES:
        return builtin_study(arg)
    raise UsageError(f"sweep: {arg}: no such study file or built-in study (built-ins: {', '.join(BUILTIN_STUDIES)})")


def run(args) -> int:
    from rich.console import Console

    from gcs.sweep_engine import DEFAULT_TIMEOUT_S, SweepSettings, run_sweep
    from gcs.sweep_results import read_results
    from gcs.sweep_summary import summarize

    out = Console()
    if args.study == "report":
        return _report(args, out)
    if args.results is not None or args.plots is not None:
        raise UsageError("sweep: a second file and --plots go with 'report': uavcoord sweep report RESULTS.parquet")
    if args.study.endswith(".parquet"):
        summarize(read_results(args.study), out)
        return 0
    if args.workers is not None and args.workers < 0:
        raise UsageError("sweep: --workers: expected 0 (in this process) or more")
    if args.batch is not None and args.batch < 1:
        raise UsageError("sweep: --batch: expected at least 1")
    if args.scheduler is not None and args.workers is not None:
        raise UsageError("sweep: --workers is for the LocalCluster; an existing --scheduler keeps its own")
    if args.timeout is not None and not args.timeout >= 0:
        raise UsageError(f"sweep: --timeout: expected seconds, 0 or more (0: no limit), got {args.timeout:g}")
    study = _study(args.study)
    path = Path(args.out or f"{study.name}.parquet")
    timeout_s = DEFAULT_TIMEOUT_S if args.timeout is None else (None if args.timeout in (0, math.inf) else args.timeout)
    settings = SweepSettings(scheduler=args.scheduler, workers=args.workers, batch=args.batch, fresh=args.fresh,
                             progress=not args.no_progress, timeout_s=timeout_s)
    try:
        outcome = run_sweep(study, path, settings)
    except KeyboardInterrupt:
        Console(stderr=True).print(f"interrupted: the finished runs are saved in {path}.parts; "
                                   f"run the same command again to resume")
        return 130
    summarize(outcome.table, out, outcome=outcome)
    out.print(f"results: {path} ({outcome.table.num_rows} rows)")
    return 0


def _report(args, out) -> int:
    """``uavcoord sweep report RESULTS.parquet [--plots DIR]``: the summary, and its pictures as PNG."""
    from gcs.sweep_plots import write_report_plots
    from gcs.sweep_results import read_results
    from gcs.sweep_summary import summarize

    if args.results is None or not args.results.endswith(".parquet"):
        raise UsageError("sweep report: expected a results file: uavcoord sweep report RESULTS.parquet")
    path = Path(args.results)
    folder = Path(args.plots) if args.plots is not None else path.parent
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"sweep report: --plots {folder}: not a folder")
    table = read_results(path)
    summarize(table, out)
    try:
        written = write_report_plots(table.to_pylist(), folder, path.stem)
    except OSError as exc:
        raise UsageError(f"sweep report: cannot write the pictures in {folder}: {exc.strerror or exc}") from None
    for p in written:
        out.print(f"wrote {p}")
    return 0
