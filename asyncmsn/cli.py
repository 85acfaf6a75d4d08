"""Command line: ``asyncmsn validate | run | batch | plot | animate | reproduce | stability``.

Expected mistakes (a bad scenario, a missing run folder) are reported as one line each on
stderr with exit status 2, never as a traceback; anything else is a bug and is left to raise.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import math
import os
import sys
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

# First, before numpy loads: it reads the BLAS thread counts once.
from asyncmsn import __version__, blas  # noqa: F401
from asyncmsn.config import ConfigError, load_config
from asyncmsn.config.loader import top_level_keys

if TYPE_CHECKING:
    # For the annotation only: batch alone imports the process pool (start-up of run).
    from concurrent.futures import Executor

__all__ = ["main"]

EXIT_USER_ERROR = 2
"""Exit status for a mistake in the user's input (as argparse uses for bad arguments)."""


DASK_TIMEOUT = 5.0
"""Seconds to wait for a Dask scheduler to answer before giving up."""


class UserError(Exception):
    """An expected mistake in the user's input, reported as a single line."""


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line.

    Args:
        argv: Arguments without the program name; ``None`` reads ``sys.argv``.

    Returns:
        The exit status: 0 on success, 1 when a batch has runs that failed (or was
        interrupted), 2 for a mistake in the input.
    """
    args = _parser().parse_args(argv)
    try:
        return args.handler(args)
    except ConfigError as exc:
        for line in exc.lines:
            print(line, file=sys.stderr)
    except UserError as exc:
        print(f"asyncmsn {args.command}: {exc}", file=sys.stderr)
    return EXIT_USER_ERROR


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="asyncmsn", description="Asynchronous mobile sensor network simulator."
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    validate = commands.add_parser(
        "validate", help="check a scenario file, or every point of a sweep file"
    )
    validate.add_argument("config", metavar="FILE", help="scenario or sweep YAML file")
    _add_config_options(validate)
    _add_allow_long(validate)
    validate.set_defaults(handler=_validate)

    run = commands.add_parser("run", help="simulate a scenario and record it to a folder")
    run.add_argument(
        "config", metavar="CONFIG", nargs="?", help="scenario YAML file (default: embedded)"
    )
    run.add_argument(
        "--out", metavar="DIR", type=Path, help="output folder (default: results/<config stem>)"
    )
    _add_config_options(run)
    _add_allow_long(run)
    run.set_defaults(handler=_run)

    batch = commands.add_parser(
        "batch", help="run every point of a sweep file into a batch folder (resumable)"
    )
    batch.add_argument("sweep", metavar="SWEEP", help="sweep YAML file (base + sweep:)")
    batch.add_argument(
        "--out", metavar="DIR", type=Path, help="batch folder (default: results/<sweep stem>)"
    )
    batch.add_argument(
        "--workers",
        metavar="N",
        type=int,
        help="worker processes (default: all cores; 0 runs in this process)",
    )
    batch.add_argument(
        "--dask",
        metavar="ADDRESS",
        help="run on Dask: 'local' starts a LocalCluster, else a scheduler address "
        "(tcp://host:port); needs the dask extra",
    )
    batch.add_argument(
        "--retry-failed", action="store_true", help="rerun only the runs that failed before"
    )
    _add_allow_long(batch)
    batch.set_defaults(handler=_batch)

    plot = commands.add_parser("plot", help="draw the figures of a recorded run")
    plot.add_argument("run_dir", metavar="RUN_DIR", type=Path, help="folder written by 'run'")
    plot.set_defaults(handler=_plot)

    animate = commands.add_parser(
        "animate", help="animate a recorded run: robots, the graph each uses, robots down"
    )
    animate.add_argument("run_dir", metavar="RUN_DIR", type=Path, help="folder written by 'run'")
    animate.add_argument(
        "--out", metavar="FILE", type=Path, help="run.gif or run.mp4 (default: RUN_DIR/run.gif)"
    )
    animate.add_argument(
        "--fps", type=float, default=10.0, help="frames per second of playback (default: 10)"
    )
    animate.add_argument(
        "--every", metavar="N", type=int, default=1, help="every N-th state sample (default: 1)"
    )
    animate.add_argument("--dpi", type=float, default=80.0, help="pixels per inch (default: 80)")
    animate.add_argument(
        "--size",
        metavar="WxH",
        default="6x6",
        help="figure width x height in inches (default: 6x6)",
    )
    animate.set_defaults(handler=_animate)

    reproduce = commands.add_parser(
        "reproduce", help="run the paper's experiments (configs/paper) and draw every figure"
    )
    reproduce.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        default=Path("results/reproduce"),
        help="figures, outcome tables and the batch folder (default: results/reproduce)",
    )
    reproduce.add_argument(
        "--configs",
        metavar="DIR",
        type=Path,
        default=Path("configs/paper"),
        help="one scenario file per experiment (default: configs/paper)",
    )
    reproduce.add_argument(
        "--workers", metavar="N", type=int, default=2, help="processes (default: 2; 0: here)"
    )
    reproduce.add_argument(
        "--scale",
        type=float,
        default=1.0,
        help="factor on every duration and fault time, for a quick look (default: 1)",
    )
    reproduce.set_defaults(handler=_reproduce)

    stability = commands.add_parser(
        "stability",
        help="linear stability of the configured system about the nearby equilibrium",
    )
    stability.add_argument("config", metavar="FILE", help="scenario YAML file")
    _add_config_options(stability)
    stability.add_argument("--json", action="store_true", help="print one JSON object")
    stability.add_argument(
        "--replications",
        metavar="R",
        type=_positive_int,
        default=8,
        help="Monte Carlo replications, for jitter or random latency (default: 8)",
    )
    stability.add_argument(
        "--periods",
        metavar="N",
        type=_positive_int,
        default=200,
        help="Monte Carlo beacon periods per replication (default: 200)",
    )
    stability.set_defaults(handler=_stability)
    return parser


def _add_config_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--set",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        dest="overrides",
        help="override a dotted key with a YAML value, e.g. radio.rate=2 (repeatable)",
    )
    parser.add_argument("--seed", type=int, help="root random seed, replacing the file's")


def _add_allow_long(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--allow-long",
        action="store_true",
        help="run a scenario even if its estimated work is above the bound "
        "(asyncmsn.config.work: robots x rate x duration, ...)",
    )


def _check_work(cfg, label: str, allow_long: bool) -> None:
    """Refuse, before anything is written, a scenario whose estimated work is out of bounds."""
    if allow_long:
        return
    from asyncmsn.config.work import refusal

    problem = refusal(cfg)
    if problem:
        raise UserError(f"{label}: {problem}")


def _validate(args: argparse.Namespace) -> int:
    if {"sweep", "base"} & top_level_keys(args.config):
        if args.overrides or args.seed is not None:
            raise UserError("--set and --seed apply to scenario files, not to sweep files")
        from asyncmsn.experiments.sweepfile import load_sweep

        sweep = load_sweep(args.config)
        for number, point in enumerate(sweep.points):
            _check_work(point.config, _point_label(args.config, number, point), args.allow_long)
        print(f"{args.config}: ok ({len(sweep.points)} runs)")
        return 0
    cfg = load_config(args.config, args.overrides, args.seed)
    _check_work(cfg, args.config, args.allow_long)
    print(f"{args.config}: ok")
    return 0


def _point_label(sweep: str, number: int, point) -> str:
    params = ", ".join(f"{key}={_format(value)}" for key, value in point.params.items())
    return f"{sweep}: point {number}" + (f" ({params})" if params else "")


def _output_folder(path: Path, create: bool = True) -> Path:
    """Check, before any work, that ``path`` can be the output folder; create it if asked."""
    if path.exists() and not path.is_dir():
        raise UserError(f"--out {path}: exists and is not a folder")
    if not create:
        return path
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"--out {path}: cannot create the folder ({exc.strerror})") from None
    return path


@contextlib.contextmanager
def _collector_paused() -> Iterator[None]:
    """Pause Python's cyclic garbage collector over imports, then freeze what they made.

    Importing numpy's, scipy's, numba's and matplotlib's modules creates some 200 000 objects
    that live as long as the process; as they pile up the collector scans them again and
    again, finding no garbage (about a fifth of a 10-robot run's CPU time). Frozen
    (``gc.freeze``), they are left out of later collections; new objects are collected as
    before. Garbage already there is collected first (about 10 ms): frozen, it would never be.
    Only the first call, the one that imports, pauses and freezes: an in-process caller
    running many scenarios (tests, notebooks) must not freeze each run's leftovers.
    """
    if "asyncmsn.simulation" in sys.modules:
        yield
        return
    gc.collect()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        gc.enable()


def _run(args: argparse.Namespace) -> int:
    # Load first: a bad scenario must fail before anything is written.
    cfg = load_config(args.config, args.overrides, args.seed)
    label = args.config or "default scenario"
    _check_work(cfg, label, args.allow_long)
    out_dir = args.out or Path("results") / (Path(args.config).stem if args.config else "default")
    _output_folder(Path(out_dir))

    # A small run costs less in interpreted kernels than in loading numba and compiled ones.
    from asyncmsn import jit
    from asyncmsn.config.work import estimate

    if estimate(cfg).copies_bound <= jit.INTERPRET_AT_MOST:
        jit.interpret()
    from asyncmsn.picture import PictureProcess

    painter = None
    try:
        # Imported here so that 'validate' works without the simulation stack; the plotting
        # stack too, as every run draws its picture: in a child forked before the simulation
        # stack is imported, which imports it on another core meanwhile, or else here.
        with _collector_paused():
            painter = PictureProcess.start()
            if painter is None:
                import asyncmsn.plots  # noqa: F401
            from asyncmsn.progress import RunProgress
            from asyncmsn.simulation import run_to_folder

        progress = RunProgress(cfg.duration, label)
        try:
            result = run_to_folder(
                cfg, out_dir, progress=progress, picture=painter.draw if painter else True
            )
        finally:
            progress.close()
    finally:
        if painter is not None:
            painter.close()
    print(f"{label}: done")
    for line in _summary_lines(getattr(result, "summary", None) or {}):
        print(f"  {line}")
    print(f"results in {out_dir}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from asyncmsn.experiments.reproduce import reproduce

    if not args.configs.is_dir():
        raise UserError(f"{args.configs}: no such folder of scenario files")
    if args.scale <= 0 or args.workers < 0:
        raise UserError("--scale must be > 0 and --workers >= 0")
    _output_folder(Path(args.out), create=False)  # reproduce checks its scenarios first
    try:
        outcomes = reproduce(args.configs, args.out, scale=args.scale, workers=args.workers)
    except FileNotFoundError as exc:
        raise UserError(str(exc)) from None
    print(f"{len(outcomes)} experiments; figures and outcomes.md in {args.out}")
    return 0


def _batch(args: argparse.Namespace) -> int:
    from asyncmsn.experiments.batch import run_batch
    from asyncmsn.experiments.sweepfile import load_sweep

    # Every point is validated before anything runs or is written.
    sweep = load_sweep(args.sweep)
    for number, point in enumerate(sweep.points):
        _check_work(point.config, _point_label(args.sweep, number, point), args.allow_long)
    out = args.out or Path("results") / Path(args.sweep).stem
    if args.workers is not None and args.workers < 0:
        raise UserError("--workers must be >= 0")
    _output_folder(Path(out), create=False)
    try:
        with _executor(args) as executor:
            # Created only once the executor is up: an unreachable scheduler leaves nothing.
            _output_folder(Path(out))
            report = run_batch(sweep, out, executor, retry_failed=args.retry_failed)
    except KeyboardInterrupt:
        # The finished runs are on disk and the tables written: say how to go on.
        print(f"{args.sweep}: interrupted; run the same command again to resume", file=sys.stderr)
        return 1
    print(
        f"{args.sweep}: {report.total} runs: {report.done} done now, {report.skipped} already "
        f"done, {report.failed_total} failed, {report.not_run} not run ({report.seconds:.1f} s)"
    )
    if report.problem:
        print(f"  {report.problem}")
    if report.failed_total:
        print(f"  failures in {out / 'errors.parquet'}; rerun them with --retry-failed")
    print(f"results in {out}")
    return 0 if report.ok else 1


@contextlib.contextmanager
def _executor(args: argparse.Namespace) -> Iterator[Executor | None]:
    """The executor ``batch`` runs on: Dask, a process pool, or none (this process)."""
    if args.dask:
        if args.dask != "local":
            _reachable(args.dask)
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError as exc:
            raise UserError(
                f"--dask needs dask.distributed ({exc}); pip install 'asyncmsn[dask]'"
            ) from exc
        if args.dask == "local":
            cluster = LocalCluster(
                n_workers=args.workers or os.cpu_count(), threads_per_worker=1, processes=True
            )
            with cluster, Client(cluster) as client:
                yield client.get_executor()
        else:
            try:
                client = Client(args.dask, timeout=DASK_TIMEOUT)
            except (OSError, TimeoutError) as exc:
                message = f"--dask {args.dask}: cannot connect to the scheduler ({exc})"
                raise UserError(message) from None
            with client:
                yield client.get_executor()
    elif args.workers == 0:
        yield None
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(args.workers or os.cpu_count()) as pool:
            yield pool


def _reachable(address: str) -> None:
    """Fail in one line, within ``DASK_TIMEOUT``, if nothing listens at a scheduler address.

    Dask's client would retry for 30 s and end in a long traceback; a plain TCP connection
    tells a wrong host or port at once.
    """
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        host, port = parts.hostname, parts.port
    except ValueError:
        host = port = None
    if not host or port is None:
        raise UserError(
            f"--dask {address}: expected 'local' or a scheduler address tcp://HOST:PORT"
        )
    if parts.scheme not in ("tcp", "tls"):
        return  # other transports (inproc, ucx) are Dask's to check
    try:
        with socket.create_connection((host, port), timeout=DASK_TIMEOUT):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise UserError(
            f"--dask {address}: no scheduler reachable at {host}:{port} ({reason}); start one "
            "(dask scheduler) or use --dask local"
        ) from None


def _plot(args: argparse.Namespace) -> int:
    from asyncmsn.recording.writer import unfinished

    problem = unfinished(args.run_dir, ("states.parquet", "metrics.parquet"))
    if problem:
        raise UserError(problem)

    # Imported here so that the other commands work without matplotlib.
    from asyncmsn.plots import plot_run

    for path in plot_run(args.run_dir):
        print(path)
    return 0


def _animate(args: argparse.Namespace) -> int:
    size = _size(args.size)
    for name, value in (("--fps", args.fps), ("--every", args.every), ("--dpi", args.dpi)):
        if not (value > 0 and math.isfinite(value)):
            raise UserError(f"{name} must be a positive number, got {value:g}")

    if args.out is not None:
        if args.out.is_dir():
            raise UserError(f"--out {args.out}: is a folder; name a .gif or .mp4 file")
        _output_folder(args.out.parent)

    # Imported here so that the other commands work without matplotlib.
    from asyncmsn.animate import AnimateError, animate_run

    try:
        path = animate_run(
            args.run_dir, args.out, every=args.every, fps=args.fps, size=size, dpi=args.dpi
        )
    except AnimateError as exc:
        raise UserError(str(exc)) from exc
    print(path)
    return 0


def _size(text: str) -> tuple[float, float]:
    """``WxH`` in inches as ``(width, height)``, both positive."""
    try:
        width, height = (float(part) for part in text.lower().split("x"))
    except ValueError:
        raise UserError(f"--size must be WIDTHxHEIGHT in inches, e.g. 6x6, got {text!r}") from None
    if not (width > 0 and height > 0):
        raise UserError(f"--size must be positive, got {text!r}")
    return width, height


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _stability(args: argparse.Namespace) -> int:
    cfg = load_config(args.config, args.overrides, args.seed)
    if cfg.controller.kind != "spring":
        raise UserError(
            f"the stability theory is for the spring law; controller.kind is {cfg.controller.kind}"
        )
    if not cfg.controller.enabled:
        raise UserError("controller.enabled is false: the robots do not move, nothing to judge")

    # Imported here so that 'validate' works without scipy.linalg and the simulation stack.
    from asyncmsn.theory.scenario import analyse

    analysis = analyse(cfg, replications=args.replications, periods=args.periods)
    if args.json:
        import json

        print(json.dumps(analysis.as_dict(), indent=2))
        return 0
    for line in stability_lines(args.config, analysis.as_dict()):
        print(line)
    return 0


def stability_lines(name: str, report: Mapping[str, Any]) -> list[str]:
    """The text of ``asyncmsn stability``: verdict first, then the caveats, then the figures."""
    lines = [f"verdict: {report['verdict']} ({report['reason']})"]
    caveats = [f"warning: {w}" for w in report["warnings"]]
    caveats += [f"not modelled: {i['feature']}: {i['reason']}" for i in report["ignored"]]
    lines.append("caveats: none" if not caveats else "caveats:")
    lines += [f"  - {c}" for c in caveats]
    model, eq = report["model"], report["equilibrium"]
    lines.append(f"{name}: {_describe_model(model)}")

    def number(value: Any, unit: str = "") -> str:
        if value is None:
            return "none"
        return f"{value:.6g}{unit}"

    lines.append(f"  rate: {report['rate']:.6g} Hz (period {report['period']:.6g} s)")
    if report["critical_rate"] is not None or report["critical_period"] is not None:
        lines.append(f"  critical_rate: {number(report['critical_rate'], ' Hz')}")
        lines.append(f"  critical_period: {number(report['critical_period'], ' s')}")
    factor = number(report["factor_per_period"])
    if report.get("factor_stderr") is not None:
        factor += f" +- {report['factor_stderr']:.2g} (Monte Carlo, 1 s.e.)"
    lines.append(f"  factor_per_period: {factor}")
    for key in ("worst_case_one_lost_round_rate", "lossless_critical_rate"):
        if key in report:
            lines.append(f"  {key}: {number(report[key], ' Hz')}")
    lines.append(
        f"  equilibrium: relaxed by {eq['moved']:.3g} m, stored energy {eq['energy']:.6g} m^2/s^2,"
        f" largest force {eq['max_force']:.3g} m/s^2 (at the start {eq['start_max_force']:.3g})"
    )
    lines.append(f"  lambda_max: {eq['lambda_max']:.6g} 1/s^2")
    lines.append(f"  damping: {eq['damping']:.6g} 1/s")
    lines.append(
        f"  zero_modes: {eq['rigid_modes'] + eq['mechanisms']} "
        f"({eq['rigid_modes']} rigid, {eq['mechanisms']} mechanisms)"
    )
    lines.append(f"  negative_modes: {eq['negative_modes']}")
    return lines


def _describe_model(model: Mapping[str, Any]) -> str:
    kind = {
        "lifted": "exact lifted map",
        "mean_square": "mean-square (second moment) under i.i.d. per-copy loss",
        "monte_carlo": "Lyapunov exponent by Monte Carlo",
    }[model["kind"]]
    latency = model["latency"]
    delay = ", ".join(f"{k} {v:g} s" for k, v in latency.items() if k != "kind")
    parts = [
        f"{model['hold']} hold",
        f"inner loop {model['inner_loop_rate']:g} Hz" if model["inner_loop_rate"] else None,
        f"neighbours: {model['neighbour_positions']}",
        f"{model['synchrony']} beacons",
        f"{latency['kind']} latency ({delay})",
        "no loss" if model["loss"] == "none" else
        f"loss per copy (mean delivery {model['loss']['mean_delivery']:.3g})",
    ]  # fmt: skip
    return f"{kind}; " + ", ".join(p for p in parts if p)


def _summary_lines(summary: Mapping[str, Any]) -> list[str]:
    """Pick the headline entries of a run summary as ``key: value`` lines.

    The whole summary is in the run folder; the terminal gets the verdict, the final energies,
    a sweeping formation's swept area and largest shape error, the covered fraction of the
    coverage region (saying which region), and the traffic counts, in that order, or every
    entry if none of those is present.
    """
    headline = [k for k in summary if k == "verdict"]
    headline += [k for k in summary if k in ("final_potential_energy", "final_kinetic_energy")]
    headline += [k for k in summary if k == "final_total_energy"]
    headline += [k for k in summary if k in ("final_swept_area", "max_formation_error")]
    headline += [k for k in summary if k in ("broadcasts", "packets")]
    lines = []
    for key in headline or list(summary):
        line = f"{key}: {_format(summary[key])}"
        if key == "verdict" and summary.get("verdict_reason"):
            line += f" ({summary['verdict_reason']})"
        lines.append(line)
    if headline and "final_coverage_fraction" in summary:
        lines.insert(
            len([k for k in headline if k != "broadcasts" and k != "packets"]),
            _coverage_line(summary),
        )
    return lines


REGION_SOURCES = {
    "coverage.region": "coverage.region",
    "world.arena": "the arena",
    "default": "default region: room for a lattice at spacing c, see coverage.region",
}
"""How the headline names where the coverage region came from."""


def _coverage_line(summary: Mapping[str, Any]) -> str:
    """``coverage: 69.1 % of ... m² (source)``: the covered area against its region."""
    box = summary.get("coverage_region_box")
    where = f" [{', '.join(f'{v:.4g}' for v in box)}]" if box else ""
    source = summary.get("coverage_region_source", "default")
    return (
        f"coverage: {100 * summary['final_coverage_fraction']:.1f} % of "
        f"{summary['coverage_region_area']:.6g} m²{where} "
        f"({summary['final_coverage_area']:.6g} m² covered; {REGION_SOURCES.get(source, source)})"
    )


def _format(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, Mapping):
        return ", ".join(f"{k}={_format(v)}" for k, v in value.items())
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_format(v) for v in value) + "]"
    return str(value)
