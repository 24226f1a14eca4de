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
from .errors import ExohandError, InvalidInputError

DEFAULT_OUT = Path("exohand-results")
# Testbed protocols whose runs record replay frames (experiments.REPLAY_FPS): --view replays them
REPLAYS = frozenset({"hand_pinch_force", "hand_grasp_hold"})
# Bounds of the sizes a command line can ask for, checked when it is parsed (issue 19), with
# what they cost here (2 cores): a plant seed is ≈ 29 jobs, ≈ 4 min of computing.
MAX_SEEDS = 100
SEED_MINUTES = 4
MAX_WORKERS = 64

# The demo's sample pose and torques: a relaxed pinch posture of the index finger.
DEMO_Q_DEG = (5.0, 30.0, 40.0, 20.0)  # MCP ab/ad, MCP f/e, PIP, DIP [deg]
DEMO_TAU = (0.0, 0.10, 0.05, 0.02)  # [N·m]


class NoPlanError(ExohandError):
    """A planning run that kept no plan: exits 1, with what rejected the candidates."""


class CommandLineError(ExohandError):
    """A command-line value or output location that cannot be used (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse, with every usage error reported as one line and exit status 2."""

    def error(self, message: str):  # noqa: D102 - argparse's hook
        _fail(message)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 done, 1 no plan, 2 error, 130 stop)."""
    parser = _parser()
    args = parser.parse_args(argv)  # --help, --version and usage errors exit here (0 or 2)
    if not hasattr(args, "func"):
        getattr(args, "help_parser", parser).print_help()
        return 0
    try:
        return args.func(args)
    except NoPlanError as exc:  # the run worked and found nothing: not a usage error
        print(f"exohand: no plan: {' '.join(str(exc).split())}", file=sys.stderr, flush=True)
        return 1
    except ExohandError as exc:
        return _report(str(exc))
    except OSError as exc:  # a folder that became unwritable mid-run, a full disk
        where = f"{exc.filename}: " if exc.filename else ""
        return _report(f"{where}{exc.strerror or exc}")
    except KeyboardInterrupt:
        print("exohand: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        return _report("out of memory (a smaller run, or fewer --workers)")
    except Exception as exc:  # noqa: BLE001 - the promise: one line, never a traceback
        return _report(f"internal error, please report it: {type(exc).__name__}: {exc}")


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


def _library(module: str, name: str):
    """A bound the library defines, read when an option is parsed.

    Not at import: ``exohand reproduce --out <file>`` must fail in well under a second,
    imports included.
    """
    def get():
        import importlib

        return getattr(importlib.import_module(f"exohand.{module}"), name)
    return get


MAX_GRID = _library("exo.rom", "MAX_GRID")
MAX_FIT_CANDIDATES = _library("exo.rom", "MAX_FIT_CANDIDATES")
MAX_PATH_SAMPLES = _library("tasks.fingertip_path", "MAX_SAMPLES")
MAX_GRASP_SAMPLES = _library("grasp.planner", "MAX_SAMPLES")


def _int_at_least(low: int, high=None, cost: str = ""):
    """An integer >= ``low`` (and <= ``high``, a number or a getter).

    ``cost`` says what the upper bound costs and goes into the message.
    """
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if v < low:
            raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {text!r}")
        hi = high() if callable(high) else high
        if hi is not None and v > hi:
            note = f" ({cost})" if cost else ""
            raise argparse.ArgumentTypeError(f"must be an integer <= {hi}{note}, got {text!r}")
        return v
    parse.__name__ = f"integer >= {low}"
    return parse


def _at_most(high, cost: str):
    """A finite number > 0 and <= ``high`` (a number or a getter).

    ``cost`` says what the bound costs and goes into the message.
    """
    def parse(text: str) -> float:
        v = _positive(text)
        hi = high() if callable(high) else high
        if v > hi:
            raise argparse.ArgumentTypeError(f"must be <= {hi:g} ({cost}), got {text!r}")
        return v
    parse.__name__ = "number > 0"
    return parse


def _file(text: str) -> Path:
    """An input file path (not empty)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must be a file path, got {text!r}")
    return Path(text)


def _folder(text: str) -> Path:
    """An output folder path; the empty string is refused (it would mean the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must be a folder path, got {text!r}")
    return Path(text)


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
    demo.add_argument("--out", type=_folder, default=DEFAULT_OUT / "demo",
                      help="folder for demo.json (default: %(default)s)")
    demo.set_defaults(func=_demo)

    gen = sub.add_parser("urdf", help="regenerate the URDFs from the anthropometric geometry",
                         formatter_class=fmt)
    gen.add_argument("--out", type=_folder, required=True, help="folder to write the URDFs into")
    gen.add_argument("--hand-length", type=_positive, default=0.19, help="hand length [m]")
    gen.add_argument("--hand-breadth", type=_positive, default=0.085, help="hand breadth [m]")
    gen.add_argument("--side", choices=("right", "left"), default="right", help="which hand")
    gen.add_argument("--brace-deg", type=_finite, default=0.0, metavar="DEG",
                     help="the thumb module's braced MCP ab/ad [deg], inside that joint's range: "
                          "a fixed joint at this angle in the exo URDFs (default: %(default)s)")
    gen.set_defaults(func=_urdf)

    exo = sub.add_parser("exo", help="exoskeleton module tools (rom, fit)", formatter_class=fmt)
    exo.set_defaults(help_parser=exo)
    exo_sub = exo.add_subparsers(title="exo commands", metavar="EXO_COMMAND")
    rom = exo_sub.add_parser("rom", help="range-of-motion coverage of the exo modules",
                             formatter_class=fmt)
    rom.add_argument("--finger", choices=("index", "middle", "thumb"), nargs="+",
                     default=["index", "middle", "thumb"],
                     help="modules to report (default: %(default)s)")
    rom.add_argument("--grid", type=_int_at_least(1, MAX_GRID, "the grid's total is bounded too"),
                     nargs="+", default=None, metavar="N",
                     help="grid points per finger joint (4 for a finger, 5 for the thumb with 1 "
                          "for the braced MCP ab/ad; default: 7 13 12 10 and 12 8 1 8 12)")
    rom.add_argument("--out", type=_folder, default=DEFAULT_OUT / "exo-rom",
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
    fit.add_argument("--candidates", type=_int_at_least(1, MAX_FIT_CANDIDATES, "≈ 2 ms each"),
                     default=None,
                     help="candidates per round (default: the shipped fit's, "
                          "exohand.exo.rom.FIT_SETTINGS)")
    fit.add_argument("--rounds", type=_int_at_least(1, MAX_FIT_CANDIDATES, "× the candidates"),
                     default=None,
                     help="search rounds (default: the shipped fit's)")
    fit.add_argument("--seed", type=_int_at_least(0), default=None,
                     help="random seed >= 0 (default: the shipped fit's)")
    fit.add_argument("--gain-weight", type=_nonnegative, default=None,
                     help="trade-off against the exo-to-finger angle gain (default: the shipped "
                          "fit's, 0.1)")
    fit.add_argument("--out", type=_folder, default=DEFAULT_OUT / "exo-fit",
                     help="folder for geometry_<finger>.json (default: %(default)s)")
    fit.set_defaults(func=_exo_fit)

    run = sub.add_parser("run", help="run a task from tasks/ (or a .toml path) and save results",
                         formatter_class=fmt)
    run.add_argument("task", help="task name (" + ", ".join(_task_names()) + ") or a path")
    run.add_argument("--out", type=_folder, default=None,
                     help="output folder (default: exohand-results/<task>)")
    run.add_argument("--samples", type=_int_at_least(1, MAX_PATH_SAMPLES, "≈ 1 ms a path "
                                                     "sample, ≈ 0.5 s a grasp warm start"),
                     default=None,
                     help="override the sample count (fingertip-path tasks, at least 2) or the "
                          "planner's warm starts per pose (grasp tasks; default: the task's)")
    run.add_argument("--duration", type=_at_most(1e6, "the longest path; a testbed run at most "
                                                  "120 s"), default=None,
                     help="override the duration [s] (default: the task's duration_s; testbed "
                          "tasks: up to 120 s, long enough to score)")
    _output_options(run, "animate finger and exo along the path in meshcat (fingertip-path "
                         "tasks), show the best grasp (grasp tasks), or replay the hand "
                         "plant's run (hand_pinch_force, hand_grasp_hold: its first "
                         "variant)")
    run.set_defaults(func=_run)

    grasp = sub.add_parser(
        "grasp", help="plan grasps: a grasp task (kind = \"grasp\" in tasks/ or a .toml "
                      "path: grasps.json, grasps.csv, figures), or an object — a shipped "
                      "one's name or a mesh file — its pose in the hand searched",
        formatter_class=fmt)
    grasp.add_argument("task", help="grasp task name (" + ", ".join(_task_names("grasp"))
                                    + ") or a .toml path; or a shipped object's name ("
                                    + ", ".join(_object_names()) + ") or a mesh path (.obj, "
                                      ".stl, .ply; with --mass or --density)")
    grasp.add_argument("--out", type=_folder, default=None,
                       help="output folder (default: exohand-results/<task>)")
    grasp.add_argument("--samples", type=_int_at_least(1, MAX_GRASP_SAMPLES, "≈ 0.5 s each"),
                       default=None,
                       help="override the planner's warm starts per object pose (an object: "
                            "candidates, default 48)")
    grasp.add_argument("--grasp", dest="grasp_type", default="tripod",
                       help="an object's grasp type (one of exohand.grasp.GRASP_TYPES: "
                            "tip_pinch, palmar_pinch, lateral, tripod, medium_wrap; default "
                            "tripod)")
    grasp.add_argument("--exo", default="full", choices=("full", "built", "none"),
                       help="an object's planning: the exo worn in that mode, or none")
    grasp.add_argument("--mass", type=_at_most(1e4, "[kg]"), default=None,
                       help="an object's mass to hold [kg] (default: a shipped object's own; "
                            "a mesh needs this or --density)")
    grasp.add_argument("--density", type=_at_most(1e5, "[kg/m³]"), default=None,
                       help="a mesh's density [kg/m³] (instead of --mass)")
    grasp.add_argument("--scale", type=_at_most(1e3, "a length scale"), default=1.0,
                       help="a mesh file's length unit in metres (0.001: a file in mm; "
                            "default 1)")
    grasp.add_argument("--mu", type=_at_most(10.0, "a friction coefficient"), default=0.8,
                       help="an object's friction coefficient (default %(default)s)")
    grasp.add_argument("--check", action="store_true",
                       help="an object's plans: also MuJoCo's check of each claimed capacity "
                            "(six 2 s disturbance trials at 0.9x, 1.5x and 2x; ≈ 0.1-3 s a "
                            "plan)")
    _output_options(grasp, "show the best grasp in meshcat (hand, exo, object, contacts, "
                           "friction cones, forces)")
    grasp.set_defaults(func=_grasp)

    sweep = sub.add_parser(
        "grasp-sweep", help="the grasp planner over an object set: which grasp types find "
                            "plans, bare hand and through the exo (docs/grasp_sweep.md)",
        formatter_class=fmt)
    sweep.add_argument("--out", type=_folder, default=None,
                       help=f"output folder (default: {DEFAULT_OUT / 'grasp-sweep'})")
    sweep.add_argument("--samples", type=_int_at_least(1, MAX_GRASP_SAMPLES, "≈ 0.3-2 s a "
                                                       "candidate, per object, type and hand"),
                       default=None, help="candidates per object, grasp type and hand "
                                          "(default: 8)")
    sweep.add_argument("--mass", type=_at_most(1e4, "[kg]"), default=None,
                       help="the mass every kept plan must hold [kg] (default: 0.03)")
    sweep.add_argument("--objects", default=None,
                       help="comma-separated object names of the set (default: all of it)")
    sweep.add_argument("--workers", type=_int_at_least(1, MAX_WORKERS, "≈ 0.2 GB each"),
                       default=None, help="processes in the pool (default: every core)")
    sweep.add_argument("--no-agreement", action="store_true",
                       help="skip MuJoCo's check of each cell's best plan (capacity_agreement)")
    sweep.add_argument("--markdown", action="store_true",
                       help="print only the docs page's block to stdout")
    sweep.add_argument("--results", type=_file, default=None,
                       help="with --markdown: format this grasp_sweep.json instead of rerunning")
    sweep.set_defaults(func=_grasp_sweep)

    rep = sub.add_parser("reproduce",
                         help="rerun the seed's experiments (§IV–V) on the MuJoCo testbed, "
                              "every variant over plant seeds",
                         formatter_class=fmt)
    rep.add_argument("--out", type=_folder, default=None,
                     help=f"output folder (default: {DEFAULT_OUT / 'reproduce'})")
    rep.add_argument("--seeds", type=_int_at_least(1, MAX_SEEDS, f"≈ {SEED_MINUTES} min of "
                                                   "computing a seed"), default=None,
                     help="plant seeds 1..N (default: 10; 1 gives no spread)")
    rep.add_argument("--quick", action="store_true",
                     help="2 seeds, runs capped at 2 s (a smoke run; not the reported numbers; "
                          "not with --seeds)")
    rep.add_argument("--workers", type=_int_at_least(1, MAX_WORKERS, "≈ 0.3 GB each"),
                     default=None, help="processes in the pool (default: every core)")
    rep.add_argument("--markdown", action="store_true",
                     help="print only the results page's block (docs/results.md) to stdout")
    rep.add_argument("--headline", action="store_true",
                     help="with --markdown: the README's short table instead")
    rep.add_argument("--results", type=_file, default=None,
                     help="with --markdown: format this results.json instead of rerunning")
    rep.add_argument("--block", choices=("all", "testbed", "human"), default=None,
                     help="which finger: the seed's testbed finger, a human finger, or both "
                          "(default: all)")
    rep.add_argument("--hand", action="store_true",
                     help="the hand plant's tasks instead (beyond the seed: the thumb-index "
                          "pinch through the exo), on the testbed and the human hand; default "
                          f"output {DEFAULT_OUT / 'reproduce-hand'}")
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


def _object_names() -> list[str]:
    """The shipped objects' names (``exohand.grasp.objects.load``)."""
    from .models.objects import OBJECTS

    return list(OBJECTS)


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
    from .models.objects import OBJECTS
    from .tasks import load

    mesh = Path(args.task).suffix.lower() in (".obj", ".stl", ".ply")
    if args.task in OBJECTS or mesh:
        return _grasp_object(args, mesh)
    if args.density is not None or args.scale != 1.0:
        raise CommandLineError("--density and --scale take a mesh file (.obj, .stl, .ply)")
    try:
        task = load(args.task)
    except InvalidInputError as exc:
        raise CommandLineError(f"{exc}; or a shipped object: {', '.join(OBJECTS)}; or a mesh "
                               f"file (.obj, .stl, .ply)") from None
    if type(task).__name__ != "GraspTask":
        raise CommandLineError(f"'{task.name}' is not a grasp task (kind = \"grasp\"); "
                               f"grasp tasks: {', '.join(_task_names('grasp'))}")
    return _grasp_task(task, args)


def _grasp_object(args: argparse.Namespace, mesh: bool) -> int:
    """``exohand grasp OBJECT``: plan a grasp type on an object, its pose in the hand searched.

    Exits 1 (with the rejections by cause and a hint) when no plan holds the mass.
    """
    from .exo.hand_exo import HandExo
    from .grasp import Mesh, plan_grasps
    from .grasp.objects import load as load_object
    from .hand.hand import Hand

    if args.view:
        raise CommandLineError("--view shows a grasp task's best grasp; plan the object from a "
                               "grasp task to view it")
    if args.out is not None or args.no_figures:
        raise CommandLineError("--out and --no-figures are a grasp task's (its files); an "
                               "object's plans are printed")
    if mesh:
        if (args.mass is None) == (args.density is None):
            raise CommandLineError("a mesh file needs its mass (--mass [kg]) or its density "
                                   "(--density [kg/m³]): exactly one")
        obj = Mesh.from_file(args.task, scale=args.scale, mass=args.mass, density=args.density)
    else:
        if args.density is not None or args.scale != 1.0:
            raise CommandLineError("--density and --scale take a mesh file; a shipped object "
                                   "takes --mass")
        obj = load_object(args.task) if args.mass is None else load_object(args.task,
                                                                           mass=args.mass)
    hand = Hand.default()
    hx = None if args.exo == "none" else HandExo.maestro(hand, mode=args.exo)
    samples = 48 if args.samples is None else args.samples
    name = Path(args.task).name if mesh else args.task
    print(f"planning {args.grasp_type} on {name} ({1e3 * obj.mass:g} g, μ = {args.mu:g}), "
          f"exo: {args.exo}; {samples} candidates, the object's pose searched")
    plans = plan_grasps(hand, obj, grasp=args.grasp_type, hand_exo=hx, mu=args.mu,
                        samples=samples, seed=0)
    print(plans.why)
    if not plans:
        raise NoPlanError(
            f"no {args.grasp_type} plan holds {1e3 * obj.mass:g} g on {name}; try another "
            "--grasp, a lighter --mass, more --samples, --exo none (the exo's ROM and SEA "
            "ranges bind), or a larger --mu")
    rows = []
    for rank, plan in enumerate(plans):
        x, y, z = 1e3 * plan.T_hand_object[:3, 3]
        rows.append([str(rank + 1), f"({x:.0f}, {y:.0f}, {z:.0f})",
                     f"{plan.quality['epsilon_l1']:.3f}", f"{1e3 * plan.capacity.mass:.0f}",
                     plan.capacity.direction, (plan.capacity.binding or ("—",))[0]])
        if args.check:  # MuJoCo's verdict on the claim (grasp.sweep.check_plan)
            from .grasp.sweep import check_plan

            rows[-1].append(check_plan(plan, obj, hand=hand, hand_exo=hx).verdict)
    header = ["rank", "object at [mm]", "ε_L1", "capacity [g]", "under", "limited by"]
    print(_table(header + (["MuJoCo at 0.9x / 1.5x / 2x the capacity"] if args.check else []),
                 rows))
    return 0


def _grasp_task(task, args: argparse.Namespace) -> int:
    """``exohand grasp`` (and ``exohand run`` on a grasp task): plan, evaluate, save, view."""
    from .tasks.grasp import run_grasp_task

    if getattr(args, "check", False):
        raise CommandLineError("--check checks an object's plans (exohand grasp OBJECT, e.g. "
                               "exohand grasp mug --check); a grasp task's best plans: "
                               "exohand.grasp.capacity_agreement")

    samples = task.samples if args.samples is None else args.samples
    poses = task.search_poses
    if poses * samples > MAX_GRASP_SAMPLES():  # checked before any output is made
        raise CommandLineError(
            f"--samples {samples}: {poses} object poses × {samples} warm starts = "
            f"{poses * samples}; at most {MAX_GRASP_SAMPLES()} (≈ 0.5 s each: ≈ 17 min at the "
            "bound)")
    out = _out_dir(args.out or DEFAULT_OUT / task.name)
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
            cap = e["capacity"]
            rows.append([str(rank + 1), f"{plan.quality['epsilon_l1']:.3f}", name,
                         "yes" if e["forces"].feasible else "no",
                         "∞" if cap.mass == float("inf") else f"{1e3 * cap.mass:.0f}",
                         cap.direction, (cap.binding or ("—",))[0]])
    if rows:
        print(_table(["rank", "ε_L1", "orientation", f"holds {1e3 * task.mass:g} g",
                      "capacity [g]", "under", "limited by"], rows))
    print(f"wrote {', '.join(f.name for f in files)} in {out.resolve()}")
    if not result.plans:
        raise NoPlanError(f"no grasp of {task.name} was kept ({result.plans.why}); try more "
                          "--samples, a wider [search] box or another [pose] in the task file")
    if args.view:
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
    replay = task.protocol in REPLAYS
    if args.view and not replay:
        raise CommandLineError(
            f"--view animates fingertip-path tasks and replays the hand plant's runs "
            f"({', '.join(sorted(REPLAYS))}); '{task.name}' is a single-finger testbed task")
    if args.duration is not None:  # long enough to score, checked before any output
        from .tasks.testbed import check_duration

        try:
            check_duration(task, args.duration)
        except ExohandError as exc:
            raise CommandLineError(f"--duration: {exc}") from None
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
    if args.view:
        from .viz.viewer import view_hand_run

        variant = result.run.jobs[0].variant
        print(f"replaying variant {variant!r} (seed {task.seed})")
        view_hand_run(result.traces, prefix=f"{variant}/", seconds=args.seconds,
                      host=args.host)
    return 0


def _grasp_sweep(args: argparse.Namespace) -> int:
    import concurrent.futures
    import time

    from ._io import json_text
    from ._validate import check_name
    from .grasp import sweep as sw

    if args.results is not None:
        if not args.markdown:
            raise CommandLineError("--results needs --markdown")
        given = [o for o, v in (("--out", args.out), ("--objects", args.objects),
                                ("--workers", args.workers), ("--samples", args.samples),
                                ("--mass", args.mass),
                                ("--no-agreement", args.no_agreement or None)) if v is not None]
        if given:
            raise CommandLineError(f"--results formats a sweep file without rerunning: "
                                   f"{', '.join(given)} would be ignored")
        try:
            data = json.loads(args.results.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise CommandLineError(f"--results {args.results}: not a readable JSON file "
                                   f"({exc})") from exc
        rows, settings = sw.from_json(data)
        print(sw.markdown(rows, settings), end="")
        return 0
    objects = sw.sweep_objects()
    if args.objects:
        names = [n.strip() for n in args.objects.split(",") if n.strip()]
        for n in names:
            check_name(n, tuple(objects), "object of the sweep's set")
        objects = {n: objects[n] for n in names}
    out = _out_dir(args.out or DEFAULT_OUT / "grasp-sweep")
    log = sys.stderr if args.markdown else sys.stdout
    workers = args.workers or os.cpu_count() or 1
    settings = {"samples": 8 if args.samples is None else args.samples,
                "mass": 0.03 if args.mass is None else args.mass, "mu": 0.8, "seed": 0,
                "agreement": not args.no_agreement}
    print(f"planning {len(objects)} objects x every grasp type x (exo, bare): "
          f"{settings['samples']} candidates each, {workers} processes", file=log)
    t0 = time.perf_counter()
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as pool:
        rows = sw.plan_sweep(objects, samples=settings["samples"], mass=settings["mass"],
                             mu=settings["mu"], seed=settings["seed"], executor=pool,
                             progress=_progress_bar("jobs"),
                             agreement=settings["agreement"])
    data = sw.to_json(rows, settings)
    data["wall_s"] = time.perf_counter() - t0
    _write_text(out / "grasp_sweep.json", json_text(data, "grasp_sweep.json"))
    block = sw.markdown(rows, settings)
    if args.markdown:
        print(block, end="")
    else:
        print(block)
        print(f"wrote {out / 'grasp_sweep.json'} ({data['wall_s']:.0f} s)")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    import concurrent.futures

    from ._io import json_text
    from .testbed.experiments import (
        HAND_RESULT_METRICS,
        QUICK_SEEDS,
        RESULT_METRICS,
        hand_markdown,
        markdown,
        reproduce_blocks,
        write_figures,
    )

    # Every option checked against the others before any work (a silently ignored option
    # would be a run the caller did not ask for).
    if args.headline and not args.markdown:
        raise CommandLineError("--headline needs --markdown")
    if args.headline and args.hand:
        raise CommandLineError("--headline is the README's seed table: not with --hand")
    required = HAND_RESULT_METRICS if args.hand else RESULT_METRICS

    def block(results: dict) -> str:
        return hand_markdown(results) if args.hand else markdown(results,
                                                                 headline=args.headline)

    if args.results is not None:
        if not args.markdown:
            raise CommandLineError("--results needs --markdown")
        given = [o for o, v in (("--out", args.out), ("--seeds", args.seeds),
                                ("--quick", args.quick), ("--workers", args.workers),
                                ("--block", args.block), ("--no-figures", args.no_figures))
                 if v not in (None, False)]
        if given:
            raise CommandLineError(f"--results formats a results file without rerunning: "
                                   f"{', '.join(given)} would be ignored")
        results = _results_file(args.results, required)
        _one_seed_markdown(len(results[required[0]]["seeds"]))
        print(block(results), end="")
        return 0
    if args.quick and args.seeds is not None:
        raise CommandLineError(f"--quick runs seeds {QUICK_SEEDS[0]}-{QUICK_SEEDS[-1]}; give "
                               "--seeds without --quick (or --quick alone)")
    n_seeds = 10 if args.seeds is None else args.seeds
    if args.markdown and not args.quick:
        _one_seed_markdown(n_seeds)
    # checked before any work
    out = _out_dir(args.out or DEFAULT_OUT / ("reproduce-hand" if args.hand else "reproduce"))
    log = sys.stderr if args.markdown else sys.stdout
    seeds = range(1, n_seeds + 1)
    workers = args.workers or os.cpu_count() or 1
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=workers)
    n = len(QUICK_SEEDS) if args.quick else n_seeds
    blocks = ("testbed", "human") if args.block in (None, "all") else (args.block,)
    what = ("the hand plant's tasks on the MuJoCo hand" if args.hand else
            "the seed's experiments on the MuJoCo testbed")
    print(f"rerunning {what} ({' and '.join(blocks)} {'hand' if args.hand else 'finger'}): "
          f"every variant, {n} plant seed{'s' if n > 1 else ''}, {workers} processes",
          file=log)
    bars = {}

    def progress(block: str, done: int, total: int) -> None:
        bars.setdefault(block, _progress_bar(f"{block} jobs"))(done, total)

    with pool:
        results, runs = reproduce_blocks(seeds=seeds, quick=args.quick, executor=pool,
                                         progress=progress, blocks=blocks, hand=args.hand)
    text = json_text(results, "results.json")  # a metric the runs could not score: no file
    out.mkdir(parents=True, exist_ok=True)
    _write_text(out / "results.json", text)
    if args.markdown:
        print(block(results), end="")
        return 0
    rows = []
    timing = results.pop("timing_s")
    for name in sorted(results, key=lambda n: (n.startswith("human_"), n not in RESULT_METRICS,
                                               n)):
        r = results[name]
        paper = "—" if r["paper"] is None else f"{r['paper']:g}"
        # One seed has no spread: the sd column says so instead of a 0.
        sd = "—" if len(r["seeds"]) < 2 else f"{r['sd']:.2g}"
        rows.append([name, f"{r['exohand']:.3g}", sd,
                     f"{min(r['seeds']):.3g}–{max(r['seeds']):.3g}", paper, r["unit"]])
    print(_table(["metric", "mean", "sd", "min–max", "paper", "unit"], rows))
    print("wall time: " + ", ".join(f"{b} block {s:.0f} s" for b, s in timing.items()))
    if not args.no_figures:
        write_figures(runs, out)
    page, flag = ("docs/hand_results.md", " --hand") if args.hand else ("docs/results.md", "")
    print(f"\nwrote results.json{'' if args.no_figures else ' and figures'} in "
          f"{out.resolve()} ({page} block: exohand reproduce{flag} --markdown --results "
          f"{out / 'results.json'}" + ("" if args.hand else "; README block: the same with "
                                          "--headline") + ")")
    return 0


def _one_seed_markdown(n_seeds: int) -> None:
    """The results blocks read "mean ± sd over seeds": one seed has no sd to print."""
    if n_seeds < 2:
        raise CommandLineError(
            "--markdown reports mean ± sd over plant seeds, and one seed has no spread: give "
            "--seeds 2 or more (or leave out --markdown: the table then shows no sd)")


def _results_file(path: Path, metrics: Sequence[str]) -> dict:
    """A results.json of ``reproduce``, checked: readable, UTF-8, JSON, every metric's entry."""
    from ._io import finite_number

    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CommandLineError(f"--results {path}: not UTF-8 text (invalid byte at offset "
                               f"{exc.start})") from exc
    except OSError as exc:
        raise CommandLineError(f"--results {path}: cannot read it ({exc.strerror or exc})") \
            from exc
    try:
        results = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise CommandLineError(f"--results {path}: not valid JSON ({exc})") from exc
    if not isinstance(results, dict):
        raise CommandLineError(f"--results {path}: not a results file of exohand reproduce "
                               "(a JSON object of metric to its entry)")
    n = None
    for name in metrics:
        r = results.get(name)
        ok = (isinstance(r, dict) and finite_number(r.get("exohand"))
              and finite_number(r.get("sd")) and isinstance(r.get("seeds"), list)
              and r["seeds"] and all(map(finite_number, r["seeds"]))
              and (r.get("paper") is None or finite_number(r.get("paper")))
              and isinstance(r.get("unit"), str))
        if not ok:
            raise CommandLineError(
                f"--results {path}: metric '{name}' is missing or malformed (expected "
                "exohand, sd, seeds, paper, unit, every number finite)")
        if n is None:
            n = len(r["seeds"])
        elif len(r["seeds"]) != n:
            raise CommandLineError(f"--results {path}: metric '{name}' has {len(r['seeds'])} "
                                   f"seeds, the others {n}")
    for name, r in results.items():  # the diagnostics markdown() prints, if present
        if name == "timing_s":  # {block: wall seconds}, not a metric
            if not (isinstance(r, dict) and all(map(finite_number, r.values()))):
                raise CommandLineError(f"--results {path}: 'timing_s' is malformed")
            continue
        if name not in metrics and not (
                isinstance(r, dict) and finite_number(r.get("exohand"))
                and finite_number(r.get("sd")) and isinstance(r.get("seeds"), list)
                and r["seeds"] and all(map(finite_number, r["seeds"]))
                and isinstance(r.get("unit"), str)):
            raise CommandLineError(f"--results {path}: metric '{name}' is malformed")
    return results


def _exo_rom(args: argparse.Namespace) -> int:
    from .exo.modules import START_GEOMETRY, THUMB_START_GEOMETRY, maestro_module
    from .exo.rom import default_grid, finger_grid, module_for, rom_coverage
    from .hand.hand import Hand

    if args.grid is not None:  # the grid's size checked before any folder or array is made
        total = math.prod(args.grid)
        if total > MAX_GRID():
            raise CommandLineError(
                f"--grid {' '.join(map(str, args.grid))}: {total} configurations per finger; "
                f"at most {MAX_GRID()} (≈ 1.5 s and 160 MB for the coverage at the bound)")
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

    settings = dict(FIT_SETTINGS[args.finger])
    work = ((args.candidates or settings["candidates"]) * (args.rounds or settings["rounds"]))
    if work > MAX_FIT_CANDIDATES():
        raise CommandLineError(
            f"--candidates × --rounds = {work}; at most {MAX_FIT_CANDIDATES()} (≈ 2 ms each: "
            "≈ 3 min at the bound)")
    _out_dir(args.out)
    hand = Hand.from_dimensions(hand_length=args.hand_length, hand_breadth=args.hand_breadth)
    finger = hand.finger(args.finger)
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
    from .hand.anthropometry import hand_geometry
    from .models.urdfs import write_urdfs

    abad = hand_geometry(hand_length=args.hand_length, hand_breadth=args.hand_breadth,
                         side=args.side)["thumb"].joints[2]  # the braced joint
    lo, hi = math.degrees(abad.lower), math.degrees(abad.upper)
    if not lo <= args.brace_deg <= hi:
        raise CommandLineError(f"--brace-deg: {args.brace_deg:g}° is outside {abad.name}'s "
                               f"range [{lo:g}, {hi:g}]°")
    _out_dir(args.out)
    written = write_urdfs(args.out, hand_length=args.hand_length,
                          hand_breadth=args.hand_breadth, side=args.side,
                          brace=math.radians(args.brace_deg))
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
