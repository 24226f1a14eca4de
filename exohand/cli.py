"""The ``exohand`` command: ``demo``, ``urdf``, ``exo``, ``run``, ``reproduce``, ``view``.

Degrees appear only here, at the edge (``--deg`` style inputs and printed tables); everything
passed to the library is SI.

Nothing fails silently and no work is lost: every value is checked when the command line is
parsed (out-of-range numbers, joint angles past their limits), every output folder is created
and probed for writing *before* any work starts, results are written atomically, and every
failure — a bad value, an unwritable folder, an error from the models — ends the command with
exit status 2 and one line ``exohand: error: ...`` on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import __version__, assets
from .errors import ExohandError

DEFAULT_OUT = Path("exohand-results")

# The demo's sample pose and torques: a relaxed pinch posture of the index finger.
DEMO_Q_DEG = (5.0, 30.0, 40.0, 20.0)  # MCP ab/ad, MCP f/e, PIP, DIP [deg]
DEMO_TAU = (0.0, 0.10, 0.05, 0.02)  # [N·m]


class CommandLineError(ExohandError):
    """A command-line value or output location that cannot be used (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse, with every usage error reported as one line and exit status 2."""

    def error(self, message: str):  # noqa: D102 - argparse's hook
        _fail(message)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 done, 2 error, 130 interrupted)."""
    parser = _parser()
    args = parser.parse_args(argv)  # --help, --version and usage errors exit here (0 or 2)
    if not hasattr(args, "func"):
        getattr(args, "help_parser", parser).print_help()
        return 0
    try:
        return args.func(args)
    except ExohandError as exc:
        return _report(str(exc))
    except OSError as exc:  # a folder that became unwritable mid-run, a full disk
        where = f"{exc.filename}: " if exc.filename else ""
        return _report(f"{where}{exc.strerror or exc}")
    except KeyboardInterrupt:
        print("exohand: interrupted", file=sys.stderr)
        return 130


def _report(message: str) -> int:
    print(f"exohand: error: {' '.join(message.split())}", file=sys.stderr, flush=True)
    return 2


def _fail(message: str):
    sys.exit(_report(message))


# ---------------------------------------------------------------------- value checks
def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return v


def _positive(text: str) -> float:
    v = _finite(text)
    if v <= 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return v


def _nonnegative(text: str) -> float:
    v = _finite(text)
    if v < 0.0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return v


def _int_at_least(low: int):
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if v < low:
            raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {text!r}")
        return v
    parse.__name__ = f"integer >= {low}"
    return parse


def _out_dir(path: Path, option: str = "--out") -> Path:
    """Create ``path`` and probe it for writing, before any work: a bad folder fails fast."""
    if path.exists() and not path.is_dir():
        raise CommandLineError(f"{option} {path}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".exohand-probe-"):
            pass
    except OSError as exc:
        raise CommandLineError(
            f"{option} {path}: cannot write results there ({exc.strerror or exc})") from exc
    return path


def _write_text(path: Path, text: str) -> None:
    """Write through a temporary file and an atomic rename: never a truncated result."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows every option's default, except where the help text already says it (or None)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "(default" in text or action.default in (None, False, argparse.SUPPRESS):
            return text
        return super()._get_help_string(action)


def _parser() -> argparse.ArgumentParser:
    fmt = _Formatter
    p = _Parser(
        prog="exohand",
        description="Human finger and hand-exoskeleton models for fingertip position and "
        "force control.",
        formatter_class=fmt,
    )
    p.add_argument("--version", action="version", version=f"exohand {__version__}")
    sub = p.add_subparsers(title="commands", metavar="COMMAND")

    demo = sub.add_parser(
        "demo", help="index finger FK, Jacobian and force mapping at a sample pose",
        formatter_class=fmt)
    demo.add_argument("--q-deg", type=_finite, nargs=4, default=DEMO_Q_DEG,
                      metavar=("ABAD", "MCP", "PIP", "DIP"),
                      help="index joint angles [deg], inside the joint limits "
                           "(default: %(default)s)")
    demo.add_argument("--tau", type=_finite, nargs=4, default=DEMO_TAU,
                      metavar=("ABAD", "MCP", "PIP", "DIP"),
                      help="joint torques [N·m] (default: %(default)s)")
    demo.add_argument("--out", type=Path, default=DEFAULT_OUT / "demo",
                      help="folder for demo.json (default: %(default)s)")
    demo.set_defaults(func=_demo)

    gen = sub.add_parser("urdf", help="regenerate the URDFs from the anthropometric geometry",
                         formatter_class=fmt)
    gen.add_argument("--out", type=Path, required=True, help="folder to write the URDFs into")
    gen.add_argument("--hand-length", type=_positive, default=0.19, help="hand length [m]")
    gen.add_argument("--hand-breadth", type=_positive, default=0.085, help="hand breadth [m]")
    gen.add_argument("--side", choices=("right", "left"), default="right", help="which hand")
    gen.set_defaults(func=_urdf)

    exo = sub.add_parser("exo", help="exoskeleton module tools (rom, fit)", formatter_class=fmt)
    exo.set_defaults(help_parser=exo)
    exo_sub = exo.add_subparsers(title="exo commands", metavar="EXO_COMMAND")
    rom = exo_sub.add_parser("rom", help="range-of-motion coverage of the exo modules",
                             formatter_class=fmt)
    rom.add_argument("--finger", choices=("index", "middle", "thumb"), nargs="+",
                     default=["index", "middle", "thumb"],
                     help="modules to report (default: %(default)s)")
    rom.add_argument("--grid", type=_int_at_least(1), nargs="+", default=None, metavar="N",
                     help="grid points per finger joint (4 for a finger, 5 for the thumb with 1 "
                          "for the braced MCP ab/ad; default: 7 13 12 10 and 12 8 1 8 12)")
    rom.add_argument("--out", type=Path, default=DEFAULT_OUT / "exo-rom",
                     help="folder for rom.json and rom_<finger>.png (default: %(default)s)")
    rom.set_defaults(func=_exo_rom)
    fit = exo_sub.add_parser("fit", help="fit a module's dimensions to a finger (ROM coverage); "
                                         "with the defaults it regenerates the shipped geometry",
                             formatter_class=fmt)
    fit.add_argument("--finger", choices=("index", "middle", "thumb"), default="index",
                     help="the finger wearing the module")
    fit.add_argument("--hand-length", type=_positive, default=0.19, help="hand length [m]")
    fit.add_argument("--hand-breadth", type=_positive, default=0.085, help="hand breadth [m]")
    fit.add_argument("--start", choices=("maestro", "default"), default="maestro",
                     help="start from the Maestro-derived start (as the shipped fit did) or from "
                          "the finger's fitted default")
    fit.add_argument("--candidates", type=_int_at_least(1), default=None,
                     help="candidates per round (default: the shipped fit's, "
                          "exohand.exo.rom.FIT_SETTINGS)")
    fit.add_argument("--rounds", type=_int_at_least(1), default=None,
                     help="search rounds (default: the shipped fit's)")
    fit.add_argument("--seed", type=_int_at_least(0), default=None,
                     help="random seed >= 0 (default: the shipped fit's)")
    fit.add_argument("--gain-weight", type=_nonnegative, default=None,
                     help="trade-off against the exo-to-finger angle gain (default: the shipped "
                          "fit's, 0.1)")
    fit.add_argument("--out", type=Path, default=DEFAULT_OUT / "exo-fit",
                     help="folder for geometry_<finger>.json (default: %(default)s)")
    fit.set_defaults(func=_exo_fit)

    run = sub.add_parser("run", help="run a task from tasks/ (or a .toml path) and save results",
                         formatter_class=fmt)
    run.add_argument("task", help="task name (" + ", ".join(_task_names()) + ") or a path")
    run.add_argument("--out", type=Path, default=None,
                     help="output folder (default: exohand-results/<task>)")
    run.add_argument("--samples", type=_int_at_least(1), default=None,
                     help="override the sample count (fingertip-path tasks, at least 2) or the "
                          "planner's warm starts per pose (grasp tasks; default: the task's)")
    run.add_argument("--duration", type=_positive, default=None,
                     help="override the duration [s] (default: the task's duration_s)")
    _output_options(run, "animate finger and exo along the path in meshcat (fingertip-path "
                         "tasks), or show the best grasp (grasp tasks)")
    run.set_defaults(func=_run)

    grasp = sub.add_parser(
        "grasp", help="plan a grasp task (kind = \"grasp\" in tasks/ or a .toml path): "
                      "grasps.json, grasps.csv, figures", formatter_class=fmt)
    grasp.add_argument("task", help="grasp task name (" + ", ".join(_task_names("grasp"))
                                    + ") or a path")
    grasp.add_argument("--out", type=Path, default=None,
                       help="output folder (default: exohand-results/<task>)")
    grasp.add_argument("--samples", type=_int_at_least(1), default=None,
                       help="override the planner's warm starts per object pose")
    _output_options(grasp, "show the best grasp in meshcat (hand, exo, object, contacts, "
                           "friction cones, forces)")
    grasp.set_defaults(func=_grasp)

    rep = sub.add_parser("reproduce",
                         help="rerun the seed's experiments (§IV–V) on the MuJoCo testbed, "
                              "every variant over plant seeds",
                         formatter_class=fmt)
    rep.add_argument("--out", type=Path, default=DEFAULT_OUT / "reproduce",
                     help="output folder (default: %(default)s)")
    rep.add_argument("--seeds", type=int, default=10,
                     help="plant seeds 1..N (default: %(default)s)")
    rep.add_argument("--quick", action="store_true",
                     help="2 seeds, runs capped at 2 s (a smoke run; not the reported numbers)")
    rep.add_argument("--workers", type=int, default=None,
                     help="processes in the pool (default: every core)")
    rep.add_argument("--markdown", action="store_true",
                     help="print only the results page's block (docs/results.md) to stdout")
    rep.add_argument("--headline", action="store_true",
                     help="with --markdown: the README's short table instead")
    rep.add_argument("--results", type=Path, default=None,
                     help="with --markdown: format this results.json instead of rerunning")
    rep.add_argument("--block", choices=("all", "testbed", "human"), default="all",
                     help="which finger: the seed's testbed finger, a human finger, or both "
                          "(default: %(default)s)")
    rep.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    rep.set_defaults(func=_reproduce)

    view = sub.add_parser("view", help="open a model in meshcat (hand, index, middle, thumb)",
                          formatter_class=fmt)
    view.add_argument("model", help="one of: " + ", ".join(assets.urdfs()))
    view.add_argument("--no-sweep", action="store_true", help="show the neutral pose only")
    view.add_argument("--seconds", type=_nonnegative, default=None,
                      help="close after this many seconds (default: run until Ctrl-C or "
                           "SIGTERM)")
    view.add_argument("--open", action="store_true", help="open the page in a web browser")
    view.add_argument("--host", default="127.0.0.1",
                      help="address the meshcat server listens on (0.0.0.0: every interface)")
    view.set_defaults(func=_view)
    return p


def _output_options(parser: argparse.ArgumentParser, view_help: str) -> None:
    """--no-figures, --view, --seconds and --host: the options of every task runner."""
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--view", action="store_true", help=view_help)
    parser.add_argument("--seconds", type=_nonnegative, default=None,
                        help="with --view: close after this many seconds (default: Ctrl-C)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="with --view: address the meshcat server listens on")


def _demo(args: argparse.Namespace) -> int:
    from .hand.hand import Hand

    hand = Hand.default()
    index = hand.finger("index")
    q = np.radians(args.q_deg)
    tau = np.asarray(args.tau, dtype=float)
    for name, v, lo, hi in zip(index.joint_names, q, index.lower, index.upper, strict=True):
        if not lo <= v <= hi:
            raise CommandLineError(
                f"--q-deg: joint '{name}' = {math.degrees(v):g}° is outside its range "
                f"[{math.degrees(lo):g}, {math.degrees(hi):g}]°")
    out_dir = _out_dir(args.out)
    p, J = index.fingertip_and_jacobian(q)
    f = index.fingertip_force(q, tau)
    residual = tau - index.joint_torques(q, f)
    p_hand = hand.fingertip_in_hand("index", q)

    print(f"exohand {__version__} — default right hand (HL 0.19 m, HB 0.085 m), index finger\n")
    print("Joint angles")
    print(_table(["joint", "angle [deg]", "angle [rad]", "range [deg]"],
                 [[n, f"{math.degrees(v):8.2f}", f"{v:9.5f}",
                   f"{math.degrees(lo):6.1f} … {math.degrees(hi):6.1f}"]
                  for n, v, lo, hi in zip(index.joint_names, q, index.lower, index.upper,
                                          strict=True)]))
    print("\nFingertip position (seed Eq. 1)")
    print(_table(["axis", "index_base [m]", "index_base [mm]", "hand [mm]"],
                 [[a, f"{p[i]:+.6f}", f"{1e3 * p[i]:+9.3f}", f"{1e3 * p_hand[i]:+9.3f}"]
                  for i, a in enumerate("xyz")]))
    print("\nFingertip Jacobian ∂p/∂q in index_base [m/rad] (seed Eq. 2)")
    print(_table(["", *(n.removeprefix("index_") for n in index.joint_names)],
                 [[a, *(f"{v:+.6f}" for v in J[i])] for i, a in enumerate("xyz")]))
    torques = ", ".join(f"{t:g}" for t in tau)
    print(f"\nFingertip force from joint torques τ = ({torques}) N·m (seed Eq. 3, (Jᵀ)† τ)")
    print(_table(["axis", "force [N]"], [[a, f"{f[i]:+.5f}"] for i, a in enumerate("xyz")]))
    print(f"  |f| = {np.linalg.norm(f):.5f} N;  torque no fingertip force balances "
          f"|τ − Jᵀf| = {np.linalg.norm(residual):.3e} N·m")

    out = out_dir / "demo.json"
    _write_text(out, json.dumps({
        "finger": "index", "q_rad": q.tolist(), "tau_Nm": tau.tolist(),
        "fingertip_m": p.tolist(), "fingertip_in_hand_m": p_hand.tolist(),
        "jacobian_m_per_rad": J.tolist(), "fingertip_force_N": f.tolist(),
        "unbalanced_torque_Nm": residual.tolist(),
    }, indent=2) + "\n")
    print(f"\nwrote {out.resolve()}")
    return 0


def _task_names(kind: str | None = None) -> tuple[str, ...]:
    from . import assets
    from .tasks import names

    try:
        found = names()
        if kind is None:
            return found
        # A cheap look at the kind line: loading every task to list them would be slow.
        return tuple(n for n in found if f'kind = "{kind}"' in
                     assets.task_path(n).read_text(encoding="utf-8"))
    except (ExohandError, OSError):  # pragma: no cover - only when the package data is missing
        return ()


def _run(args: argparse.Namespace) -> int:
    from .tasks import load, run
    from .tasks.fingertip_path import FingertipPathTask

    task = load(args.task)
    if type(task).__name__ == "GraspTask":
        if args.duration is not None:
            raise CommandLineError(f"--duration applies to timed tasks; '{task.name}' is a "
                                   "grasp task")
        return _grasp_task(task, args)
    if not isinstance(task, FingertipPathTask):
        return _run_testbed(task, args)
    if args.samples is not None:  # checked before any output is made
        task = task.with_samples(args.samples)
    out = _out_dir(args.out or DEFAULT_OUT / task.name)
    duration = task.duration if args.duration is None else args.duration
    print(f"running {task.name}: {task.samples} samples over {duration:g} s")
    result = run(task, progress=_progress_bar("samples"), duration=args.duration)
    result.save(out, figures=not args.no_figures)
    m = result.metrics
    print(f"  forward models vs desired: max fingertip error {m['max_position_error_m']:.2e} m, "
          f"max force error {m['max_force_error_N']:.2e} N")
    print(f"  simulated points: max distance to the surface {m['max_plane_error_m']:.2e} m, "
          f"to the path {m['max_path_error_m']:.2e} m; IK converged on "
          f"{100 * m['ik_converged_fraction']:.1f} % of samples")
    print(f"wrote traces.csv, metrics.json{'' if args.no_figures else ' and figures'} in "
          f"{Path(out).resolve()}")
    if args.view:
        from .viz.viewer import view_task

        view_task(result, seconds=args.seconds, host=args.host)
    return 0


def _grasp(args: argparse.Namespace) -> int:
    from .tasks import load

    task = load(args.task)
    if type(task).__name__ != "GraspTask":
        raise CommandLineError(f"'{task.name}' is not a grasp task (kind = \"grasp\"); "
                               f"grasp tasks: {', '.join(_task_names('grasp'))}")
    return _grasp_task(task, args)


def _grasp_task(task, args: argparse.Namespace) -> int:
    """``exohand grasp`` (and ``exohand run`` on a grasp task): plan, evaluate, save, view."""
    from .tasks.grasp import run_grasp_task

    out = _out_dir(args.out or DEFAULT_OUT / task.name)
    samples = task.samples if args.samples is None else args.samples
    poses = task.search_poses
    print(f"planning {task.name}: {'+'.join(task.fingers)} on a {type(task.obj).__name__.lower()}"
          f" ({1e3 * task.mass:g} g, μ = {task.mu:g}), exo: {task.exo}; {poses} object "
          f"pose{'s' if poses > 1 else ''} × {samples} warm starts")
    result = run_grasp_task(task, samples=args.samples, progress=_progress_bar("poses"))
    files = result.save(out, figures=not args.no_figures)
    print(result.plans.why)
    rows = []
    for rank, evaluation in enumerate(result.evaluations):
        plan = result.plans[rank]
        for name, e in evaluation.items():
            rows.append([str(rank + 1), f"{plan.quality['epsilon_l1']:.3f}", name,
                         "yes" if e["forces"].feasible else "no",
                         "—" if e["heaviest_mass"] is None else f"{1e3 * e['heaviest_mass']:.0f}",
                         (e["limit"] or ("—",))[0]])
    if rows:
        print(_table(["rank", "ε_L1", "orientation", f"holds {1e3 * task.mass:g} g",
                      "heaviest [g]", "limited by"], rows))
    print(f"wrote {', '.join(f.name for f in files)} in {out.resolve()}")
    if args.view:
        if not result.plans:
            raise CommandLineError(f"--view: no grasp to show ({result.plans.why})")
        from .viz.viewer import view_grasp

        view_grasp(result, seconds=args.seconds, host=args.host)
    return 0


def _run_testbed(task, args: argparse.Namespace) -> int:
    """``exohand run`` for a testbed task: its protocol on the plant, metrics and figures."""
    from .tasks import run

    if args.samples is not None:
        raise CommandLineError(
            f"--samples applies to fingertip-path tasks; '{task.name}' is a testbed task that "
            "runs for its duration_s at 1 kHz (use --duration)")
    if args.view:
        raise CommandLineError(
            f"--view animates fingertip-path tasks; '{task.name}' is a testbed task")
    out = _out_dir(args.out or DEFAULT_OUT / task.name)
    duration = task.duration if args.duration is None else args.duration
    print(f"running {task.name}: testbed protocol '{task.protocol}' for {duration:g} s "
          f"(seed {task.seed})")
    result = run(task, duration=args.duration, progress=_progress_bar("protocol"))
    result.save(out, figures=not args.no_figures)
    print(_table(["metric", "exohand", "paper"],
                 [[k, f"{v:.4g}", "—" if task.paper.get(k) is None else f"{task.paper[k]:g}"]
                  for k, v in result.metrics.items()]))
    files = "metrics.json" + (", traces.npz" if result.traces else "")
    print(f"wrote {files}{'' if args.no_figures else ' and figures'} in {out.resolve()}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    import concurrent.futures

    from .testbed.experiments import RESULT_METRICS, markdown, reproduce_blocks, write_figures

    if args.results is None:
        _out_dir(args.out)  # checked before any work
    if args.results is not None:
        if not args.markdown:
            raise ExohandError("--results needs --markdown")
        print(markdown(json.loads(args.results.read_text(encoding="utf-8")),
                       headline=args.headline), end="")
        return 0
    if args.headline and not args.markdown:
        raise ExohandError("--headline needs --markdown")
    if args.seeds < 2:
        raise ExohandError(f"--seeds must be at least 2 (a spread needs two), got {args.seeds}")
    log = sys.stderr if args.markdown else sys.stdout
    seeds = range(1, args.seeds + 1)
    workers = args.workers or os.cpu_count() or 1
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=workers)
    n = 2 if args.quick else args.seeds
    blocks = ("testbed", "human") if args.block == "all" else (args.block,)
    print(f"rerunning the seed's experiments on the MuJoCo testbed ({' and '.join(blocks)} "
          f"finger): every variant, {n} plant seeds, {workers} processes", file=log)
    bars = {}

    def progress(block: str, done: int, total: int) -> None:
        bars.setdefault(block, _progress_bar(f"{block} jobs"))(done, total)

    with pool:
        results, runs = reproduce_blocks(seeds=seeds, quick=args.quick, executor=pool,
                                         progress=progress, blocks=blocks)
    args.out.mkdir(parents=True, exist_ok=True)
    _write_text(args.out / "results.json", json.dumps(results, indent=2) + "\n")
    if args.markdown:
        print(markdown(results, headline=args.headline), end="")
        return 0
    rows = []
    timing = results.pop("timing_s")
    for name in sorted(results, key=lambda n: (n.startswith("human_"), n not in RESULT_METRICS,
                                               n)):
        r = results[name]
        paper = "—" if r["paper"] is None else f"{r['paper']:g}"
        rows.append([name, f"{r['exohand']:.3g}", f"{r['sd']:.2g}",
                     f"{min(r['seeds']):.3g}–{max(r['seeds']):.3g}", paper, r["unit"]])
    print(_table(["metric", "mean", "sd", "min–max", "paper", "unit"], rows))
    print("wall time: " + ", ".join(f"{b} block {s:.0f} s" for b, s in timing.items()))
    if not args.no_figures:
        write_figures(runs, args.out)
    print(f"\nwrote results.json{'' if args.no_figures else ' and figures'} in "
          f"{args.out.resolve()} (docs/results.md block: exohand reproduce --markdown --results "
          f"{args.out / 'results.json'}; README block: the same with --headline)")
    return 0


def _exo_rom(args: argparse.Namespace) -> int:
    from .exo.modules import START_GEOMETRY, THUMB_START_GEOMETRY, maestro_module
    from .exo.rom import default_grid, finger_grid, module_for, rom_coverage
    from .hand.hand import Hand

    _out_dir(args.out)
    hand = Hand.default()
    results: dict[str, dict] = {}
    for name in args.finger:
        finger = hand.finger(name)
        module = maestro_module(finger)
        held = {finger.joint_names.index(k): v for k, v in module.held.items()}
        grid = (default_grid(module) if args.grid is None
                else finger_grid(finger, tuple(args.grid), held=held))
        print(f"ROM coverage of the {name} module over {len(grid)} finger configurations inside "
              "its limits (inverse exists, slider on its rail, every transmission angle in "
              "30…150°)")
        start = THUMB_START_GEOMETRY if name == "thumb" else START_GEOMETRY
        for label, m in (("fitted (default)", module),
                         ("start of the fit", module_for(finger, start))):
            report = rom_coverage(m, grid)
            _print_report(label, report)
            results.setdefault(name, {})[label] = _report_json(report)
            if m is module:
                _rom_figure(report, args.out / f"rom_{name}.png", name)
        print()
    _write_text(args.out / "rom.json", json.dumps(
        {"grid": args.grid, "results": results}, indent=2) + "\n")
    print(f"wrote rom.json and rom_<finger>.png in {args.out.resolve()}")
    return 0


def _exo_fit(args: argparse.Namespace) -> int:
    from dataclasses import asdict

    from .exo.modules import maestro_module
    from .exo.rom import FIT_SETTINGS, fit_geometry, module_for, rom_coverage, rounded
    from .hand.hand import Hand

    _out_dir(args.out)
    hand = Hand.from_dimensions(hand_length=args.hand_length, hand_breadth=args.hand_breadth)
    finger = hand.finger(args.finger)
    settings = dict(FIT_SETTINGS[args.finger])
    if args.start == "default":
        settings["start"] = maestro_module(finger).geometry
    for key in ("candidates", "rounds", "seed", "gain_weight"):
        if getattr(args, key) is not None:
            settings[key] = getattr(args, key)
    before = rom_coverage(module_for(finger, settings["start"]))
    print(f"fitting the {args.finger} module (HL {args.hand_length} m, HB {args.hand_breadth} m), "
          f"{settings['rounds']} rounds × {settings['candidates']} candidates, seed "
          f"{settings['seed']}, gain weight {settings['gain_weight']}", flush=True)
    fitted = rounded(fit_geometry(finger, **settings, progress=_progress_bar("fit")))
    after = rom_coverage(module_for(finger, fitted))
    _print_report("start", before)
    _print_report("fitted", after)
    print(f"\n{fitted!r}")
    out = args.out / f"geometry_{args.finger}.json"
    _write_text(out, json.dumps({"finger": args.finger, "hand_length_m": args.hand_length,
                               "hand_breadth_m": args.hand_breadth, "geometry_SI": asdict(fitted),
                               "coverage_before": before.coverage,
                               "coverage_after": after.coverage}, indent=2) + "\n")
    print(f"wrote {out.resolve()}")
    return 0


def _print_report(label: str, report) -> None:
    cond = report.condition[report.covered]
    pct = np.percentile(cond, [5, 50, 95, 100]) if cond.size else [np.nan] * 4
    print(f"  {label}: coverage {100 * report.coverage:.1f} %")
    for reason, count in sorted(report.reasons.items()):
        print(f"    {reason}: {count} configurations")
    print("    interaction-Jacobian condition number where covered: "
          f"p5 {pct[0]:.2f}, median {pct[1]:.2f}, p95 {pct[2]:.2f}, max {pct[3]:.2f}")


def _report_json(report) -> dict:
    cond = report.condition[report.covered]
    pct = np.percentile(cond, [5, 50, 95, 100]) if cond.size else [np.nan] * 4
    return {"coverage": report.coverage, "reasons": report.reasons,
            "condition_p5_p50_p95_max": [float(x) for x in pct]}


def _progress_bar(label: str):
    """A text progress bar on stderr: call with (done, total).

    Redrawn in place on a terminal; elsewhere (logs, CI) one line per tenth of the work.
    """
    tty = sys.stderr.isatty()
    shown = [-1]

    def update(done: int, total: int) -> None:
        width = 30
        filled = int(width * done / max(total, 1))
        bar = f"  {label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total}"
        if tty:
            print("\r" + bar, end="\n" if done >= total else "", file=sys.stderr, flush=True)
        elif (tenth := 10 * done // max(total, 1)) > shown[0]:
            shown[0] = tenth
            print(bar, file=sys.stderr, flush=True)
    return update


def _rom_figure(report, path: Path, name: str) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - matplotlib is in the dev and plot extras
        raise ExohandError("the figure needs matplotlib: pip install 'exohand[plot]'") from exc
    # Coverage over the two flexion joints the exo drives after the rail loop (a finger's MCP
    # and PIP; the thumb's CMC and MCP), averaged over the others.
    grid, covered = report.grid, report.covered
    i, j = (1, 2) if grid.shape[1] == 4 else (1, 3)
    xs, ys = np.unique(grid[:, i]), np.unique(grid[:, j])
    frac = np.zeros((len(xs), len(ys)))
    for a, x in enumerate(xs):
        for b, y in enumerate(ys):
            sel = (grid[:, i] == x) & (grid[:, j] == y)
            frac[a, b] = covered[sel].mean()
    names = (("MCP", "PIP") if grid.shape[1] == 4 else ("CMC", "MCP"))
    fig, ax = plt.subplots(figsize=(6, 4.5), dpi=120)
    mesh = ax.pcolormesh(np.degrees(xs), np.degrees(ys), 100 * frac.T, shading="nearest",
                         vmin=0, vmax=100, cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="covered over the other joints [%]")
    ax.set_xlabel(f"finger {names[0]} flexion [deg]")
    ax.set_ylabel(f"finger {names[1]} flexion [deg]")
    ax.set_title(f"{name.capitalize()} exo ROM coverage {100 * report.coverage:.1f} %")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _urdf(args: argparse.Namespace) -> int:
    from .models.urdfs import write_urdfs

    _out_dir(args.out)
    written = write_urdfs(args.out, hand_length=args.hand_length,
                          hand_breadth=args.hand_breadth, side=args.side)
    for path in written:
        print(f"wrote {path}")
    print(f"URDFs in {args.out.resolve()}")
    return 0


def _view(args: argparse.Namespace) -> int:
    from .viz.viewer import view

    assets.urdf_path(args.model)  # an unknown model fails before a server starts
    view(args.model, seconds=args.seconds, sweep=not args.no_sweep, open_browser=args.open,
         host=args.host)
    return 0


def _table(header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(str(c)) for c in col) for col in zip(header, *rows, strict=True)]
    line = "  ".join("-" * w for w in widths)
    fmt = "  ".join(f"{{:>{w}}}" for w in widths)
    return "\n".join(["  " + fmt.format(*header), "  " + line,
                      *("  " + fmt.format(*r) for r in rows)])


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
