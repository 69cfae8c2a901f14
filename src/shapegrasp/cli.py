"""The ``shapegrasp`` command line.

Exit codes: 0 success, 2 bad input or usage (one line on stderr), 3 no
valid grasp (with the reason), 4 the setup window closed with its work
unsaved, 5 a run stopped by its hand or camera failing (``hand_fault``,
``camera_fault``), 130 a run stopped by Ctrl-C (or a ``run`` with no
confirmation), 1 an internal error (a bug: please report).
"""

import argparse
import json
import math
import re
import sys
import warnings

from . import __version__, hands, kernels
from .errors import InvalidInput, NoValidGrasp, ShapeGraspError
from .selection import METHODS
from .shaping import CONTROLLERS

EXIT_OK, EXIT_BAD_INPUT, EXIT_NO_GRASP, EXIT_NOT_SAVED = 0, 2, 3, 4
EXIT_INTERRUPTED = 130  # Ctrl-C (the shell's 128 + SIGINT), or run's missing confirmation
EXIT_FAULT = 5  # a run stopped by its hand or camera failing (hand_fault, camera_fault): the fingers were told to stop
COMMANDS = ("select", "setup", "simulate", "hand-emulator", "run", "replay", "demo", "bench")
JSON_COMMANDS = ("select", "simulate", "run", "replay", "demo")  # those with --json
FAULTS = ("hand_fault", "camera_fault")  # stop reasons that exit EXIT_FAULT
COMPILING_COMMANDS = ("select", "setup", "simulate", "run", "demo", "bench")  # they call the compiled kernels


class _UsageExit(SystemExit):
    """argparse's usage error (exit code ``EXIT_BAD_INPUT``); its one `line` has gone to stderr."""

    def __init__(self, line):
        super().__init__(EXIT_BAD_INPUT)
        self.line = line


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors on one line."""

    def error(self, message):
        line = f"{self.prog}: error: {message} (see '{self.prog} --help')"
        self._print_message(line + "\n", sys.stderr)
        raise _UsageExit(line)


def _pair(text, name, count):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != count:
        raise argparse.ArgumentTypeError(f"{name} must be {count} comma-separated numbers, got '{text}'")
    return values


def _point(text):
    return _pair(text, "--point", 2)


def _seed(text):
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"--seed must be an integer >= 0, got '{text}'")
    return value


def _window_mm(text):
    from .errors import InvalidInput
    from .shaping import ERROR_WINDOW_RANGE_MM, LoopConfig

    try:
        return LoopConfig(error_window_mm=float(text)).error_window_mm  # the loop's own rule
    except (ValueError, InvalidInput):
        lo, hi = ERROR_WINDOW_RANGE_MM
        raise argparse.ArgumentTypeError(f"--error-window-mm must be 0 (on the fingers' paths) or an arc sigma in "
                                         f"[{lo:g}, {hi:g}] mm, got '{text}'") from None


def _roi(text):
    return _pair(text, "--roi", 4)


def _add_selection_options(p, scale=True):
    p.add_argument("--method", choices=METHODS, default="reach",
                   help="grasp selection: 'reach' searches the hand's configurations on its real finger paths "
                        "(default); 'paper' is the paper's Algorithm 1")
    p.add_argument("--step-deg", type=float, default=None,
                   help="angular grid step, dividing 360, at most 5 (default 0.5 for reach, 1 for paper)")
    p.add_argument("--tolerance-deg", type=float, default=2.0, help="paper: Algorithm 1 tolerance (default 2)")
    p.add_argument("--min-spread-deg", type=float, default=90.0, help="smallest phi kept (default 90)")
    p.add_argument("--hand", choices=hands.names(), default="barrett")
    if scale:
        p.add_argument("--px-per-mm", type=float, help="reach: the camera's scale at the object; without it the "
                                                       "fingers are modelled on rays through the palm centre")
        p.add_argument("--palm", type=_palm, metavar="X,Y",
                       help="reach: the palm centre in the image (default: the object's centroid)")


def _palm(text):
    return _pair(text, "--palm", 2)


def build_parser():
    from .drivers.bh262 import FINGER_COUNTS

    parser = _Parser(prog="shapegrasp", description="Choose where robot fingers should squeeze a soft object.")
    parser.add_argument("--version", action="version", version=f"shapegrasp {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("select", help="select a grasp from an image and a desired contour")
    p.add_argument("image", help="camera image (any format OpenCV reads)")
    p.add_argument("--point", type=_point, metavar="X,Y", help="a point on the object, image pixels")
    p.add_argument("--target", help="desired contour: JSON [[x, y], ...], a mask image, or a shape spec "
                                    "(circle:scale=0.8, star:lobes=5, dent:at=0/120/240,depth=10, ...)")
    p.add_argument("--setup", help="a setup file (from 'shapegrasp setup') giving point, roi, target and settings")
    p.add_argument("--roi", type=_roi, metavar="X,Y,W,H", help="crop, image pixels")
    p.add_argument("--hue-tol", type=int, default=None,
                   help="hue tolerance, OpenCV units 0-90: use HSV tolerances instead of the adaptive colour "
                        "distance (with --sat-tol and --val-tol; 10/80/80 where not given)")
    p.add_argument("--sat-tol", type=int, default=None, help="saturation tolerance 0-255 (HSV rule)")
    p.add_argument("--val-tol", type=int, default=None, help="value tolerance 0-255 (HSV rule)")
    _add_selection_options(p)
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--out", metavar="DIR", help="write Fig. 4 and Fig. 5 into DIR")
    p.set_defaults(run=cmd_select)

    p = sub.add_parser("setup", help="set up a task interactively: crop, click the object, draw the target")
    p.add_argument("image", nargs="?", help="the initial frame (or use --camera)")
    p.add_argument("--camera", help="take the initial frame from a camera source instead")
    p.add_argument("-o", "--output", default="setup.json", help="setup file to write with 's' (default setup.json)")
    p.set_defaults(run=cmd_setup)

    p = sub.add_parser("simulate", help="shape a soft object with the simulated hand (MuJoCo)")
    _add_simulation_options(p)
    p.set_defaults(run=cmd_simulate)

    p = sub.add_parser("hand-emulator", help="serve an emulated BH8-262 on a pseudo-terminal; prints its device")
    p.add_argument("--time-scale", type=float, default=1.0, help="motion time multiplier (default 1: real timing)")
    p.add_argument("--contact", type=_contact, metavar="C1,C2,C3",
                   help=f"finger positions (counts, 0-{FINGER_COUNTS}) where an emulated object blocks F1, F2, F3")
    p.add_argument("--fault", choices=("silence", "garbage", "err", "disconnect", "disconnect_mid_move"),
                   help="start with this fault")
    p.add_argument("--seconds", type=_seconds, default=0.0, help="stop after this long (default 0: until Ctrl-C)")
    p.set_defaults(run=cmd_hand_emulator)

    p = sub.add_parser("run", help="run the task at the robot: a camera and a BH8-262")
    p.add_argument("--camera", required=True, help="camera source: image, folder, video, device:N, kinect:[DUMP], "
                                                   "realsense:[RECORDING] or rosbag:LOG")
    p.add_argument("--hand", default=None, help="hand, e.g. bh262:/dev/ttyUSB0[?mode=realtime&strain_band=N]")
    p.add_argument("--method", choices=METHODS, default=None,
                   help="grasp selection: reach (default; needs --px-per-mm for the real finger paths) or paper")
    p.add_argument("--setup", help="a setup file (versioned JSON) instead of --point/--target/--roi")
    p.add_argument("--point", type=_point, metavar="X,Y", help="a point on the object, image pixels")
    p.add_argument("--target", help="desired contour: JSON, mask, or a shape spec (dent:at=A/B/C,depth=D, "
                                    "circle:scale=0.8, ...)")
    p.add_argument("--roi", type=_roi, metavar="X,Y,W,H", help="crop, image pixels")
    p.add_argument("--duration", type=float, default=30.0, help="loop time limit, seconds (default 30)")
    p.add_argument("--out", metavar="DIR", help="write figures, summary.json, log.csv and the rosbag2 log into DIR")
    p.add_argument("--dry-run", action="store_true", help="drive the BH8-262 emulator instead of a hand")
    p.add_argument("--yes", action="store_true", help="do not wait to confirm the hand's rotation")
    p.add_argument("--px-per-mm", type=float, help="the camera's scale at the object: align the hand on its real "
                                                   "finger lines (default: the paper's lines through the centre)")
    p.add_argument("--emulator-time-scale", type=float, default=1.0, help=argparse.SUPPRESS)
    _add_loop_options(p)
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(run=cmd_run)

    p = sub.add_parser("replay", help="rebuild a run's figures and summary from its rosbag2 log")
    p.add_argument("log", help="the run's log folder (OUT/rosbag), closed or left by a crash")
    p.add_argument("--out", metavar="DIR", help="write the figures, summary.json and log.csv into DIR")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--repair", action="store_true", help="also write a closed copy of a log left by a crash")
    p.set_defaults(run=cmd_replay)

    p = sub.add_parser("demo", help="the main job on built-in defaults: a simulated sponge shaping run "
                                    "(simulate's options, with --out out and --duration 8)")
    _add_simulation_options(p, duration=8.0)
    p.set_defaults(run=cmd_simulate, out="out")

    p = sub.add_parser("bench", help="the shaping benchmark: tasks x methods -> DIR/results.jsonl and DIR/report.md")
    p.add_argument("--tasks", type=int, default=100, metavar="N", help="number of tasks (default 100)")
    p.add_argument("--methods", default="paper,reach,random,spaced,oracle",
                   help="comma-separated methods (default paper,reach,random,spaced,oracle)")
    p.add_argument("--seed", type=_seed, default=0, help="seeds the task set and the methods (default 0)")
    p.add_argument("--backend", choices=("fake", "mujoco", "sweep"), default="fake",
                   help="fake: the numpy contour model (fast); mujoco: the full simulation; sweep: MuJoCo with the "
                        "contour projected from the object's state, not rendered (default fake)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="processes of the pool or of the --dask LocalCluster (default: the CPU count, at most 2)")
    ex = p.add_mutually_exclusive_group()
    ex.add_argument("--dask", action="store_true", help="run on a Dask distributed LocalCluster")
    ex.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster (tcp://host:8786)")
    p.add_argument("--duration", type=float, default=10.0, help="loop time limit a trial, simulated s (default 10)")
    p.add_argument("--max-regrasps", type=int, default=1, metavar="K",
                   help="regrasps a trial's loop may make, 0-10 (default 1)")
    p.add_argument("--regrasp-on", default="diverging", metavar="STOPS",
                   help="the stops a regrasp may follow, comma-separated, from diverging, limit, force_limit, "
                        "rotated, finger_stall (default diverging)")
    p.add_argument("--error-window-mm", type=_window_mm, default=0.0, metavar="MM",
                   help="each trial's loop reads a finger's error over the profile around its touch: a Gaussian of "
                        "this arc sigma (1-30 mm); 0 on its path (default 0)")
    p.add_argument("--resume", action="store_true", help="continue DIR/results.jsonl, skipping finished trials "
                                                         "(with none there yet, start it)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--out", metavar="DIR", required=True, help="output folder")
    p.set_defaults(run=cmd_bench)
    return parser


def _three(text):
    return _pair(text, "--misalign", 3)


def _contact(text):
    from .drivers.bh262 import FINGER_COUNTS

    values = _pair(text, "--contact", 3)
    if not all(0.0 <= v <= FINGER_COUNTS for v in values):
        raise argparse.ArgumentTypeError(f"--contact must be 3 finger positions in [0, {FINGER_COUNTS}] counts, "
                                         f"got '{text}'")
    return values


def _seconds(text):
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"--seconds must be a number of seconds >= 0 (0: until Ctrl-C), got "
                                         f"'{text}'")
    return value


def _gains(text):
    return _pair(text, "--gains", 3)


def _add_loop_options(p):
    from .control import PIDGains

    g = PIDGains()
    p.add_argument("--gains", type=_gains, metavar="KP,KI,KD",
                   help=f"PID gains per finger, (rad/s) per px (default {g.kp:g},{g.ki:g},{g.kd:g})")
    p.add_argument("--tolerance-px", type=float, default=1.5, help="convergence bound on every |E| (default 1.5 px)")
    p.add_argument("--error-window-mm", type=_window_mm, default=0.0, metavar="MM",
                   help="read each finger's error as the least-squares depth of its dent over the profile error "
                        "around its touch: a Gaussian of this arc sigma (1-30 mm, cut at 3 sigma); 0 reads it on "
                        "the finger's path, as the paper does (default 0)")


def _loop_config(args):
    from dataclasses import replace

    from .control import PIDGains
    from .shaping import LoopConfig, regrasp_stops

    window = getattr(args, "error_window_mm", 0.0)
    gains = PIDGains() if args.gains is None else replace(PIDGains(), kp=args.gains[0], ki=args.gains[1],
                                                          kd=args.gains[2])
    return LoopConfig(gains=gains, duration=args.duration, tolerance_px=args.tolerance_px,
                      error_window_mm=window, regrasp_on=regrasp_stops(getattr(args, "regrasp_on", "diverging")))


def _add_simulation_options(p, duration=10.0):
    from .experiment import DEFAULT_TARGET

    p.add_argument("--object", default="sponge-disk",
                   help="object name (sponge-disk, sponge-rect, foam-ball) or a mask image: its largest region, "
                        "scaled to 70 mm across (default sponge-disk)")
    p.add_argument("--target", default=DEFAULT_TARGET,
                   help=f"desired contour: JSON or mask in image pixels, dent:at=A/B/C,depth=D[,width=W], or a "
                        f"shape spec (circle:scale=0.8, star:lobes=5, ...) (default {DEFAULT_TARGET})")
    p.add_argument("--setup", help="a setup file made on OUT/first_frame.png: its target and settings are used")
    p.add_argument("--duration", type=float, default=duration,
                   help=f"loop time limit, simulated seconds (default {duration:g})")
    p.add_argument("--seed", type=_seed, default=0, help="seeds placement jitter and camera noise (default 0)")
    p.add_argument("--out", metavar="DIR", help="write figures, run.mp4, summary.json and log.csv into DIR")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--misalign", type=_three, default=[0.0, 0.0, 0.0], metavar="F1,F2,F3",
                   help="deliberate finger misalignment, degrees (default 0,0,0)")
    p.add_argument("--method", choices=METHODS, default="reach",
                   help="grasp selection: reach (default, the hand's real configurations) or paper")
    p.add_argument("--hand", choices=hands.names(), default="barrett",
                   help="simulated hand: barrett (the BH-262, default) or parallel-jaw (two opposed pads; "
                        "--method reach only)")
    p.add_argument("--controller", choices=CONTROLLERS, default="pid",
                   help="loop controller: pid (the paper's, per finger; default) or jacobian (model-based)")
    p.add_argument("--max-regrasps", type=int, default=0, help="regrasps allowed when the fingers settle but the "
                                                               "shape is still far (default 0)")
    p.add_argument("--regrasp-on", default="diverging", metavar="STOPS",
                   help="with --max-regrasps: the stops a regrasp may follow, comma-separated, from diverging, "
                        "limit, force_limit, rotated, finger_stall (default diverging)")
    p.add_argument("--backend", choices=("mujoco", "fake"), default="mujoco",
                   help="physics: MuJoCo (default) or the fast numpy model")
    p.add_argument("--alignment", choices=("lines", "paper"), default="lines",
                   help="--method paper only: align its contacts on the real finger lines (default) or the "
                        "paper's lines through the centre")
    p.add_argument("--young", type=float, help="override the object's Young's modulus (Pa)")
    p.add_argument("--poisson", type=float, help="override the object's Poisson ratio")
    p.add_argument("--friction", type=float, help="override the object's friction")
    p.add_argument("--damping", type=float, help="override the object's elastic damping (s)")
    _add_loop_options(p)
    p.add_argument("--no-video", action="store_true", help="skip run.mp4")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def cmd_simulate(args):
    from .experiment import run_simulation

    if not (0 < args.duration <= 600):
        from .errors import InvalidInput

        raise InvalidInput(f"--duration must be in (0, 600] seconds, got {args.duration:g}")
    if args.alignment != "lines" and args.method != "paper":
        from .errors import InvalidInput

        raise InvalidInput(f"--alignment {args.alignment} applies to --method paper only (a reach grasp is on the "
                           "real finger lines already)")
    if args.regrasp_on != "diverging" and not args.max_regrasps:
        warnings.warn("--regrasp-on has no effect without --max-regrasps (0 regrasps allowed)")
    material = {k: getattr(args, k) for k in ("young", "poisson", "friction", "damping")
                if getattr(args, k) is not None}
    setup = None
    if getattr(args, "setup", None):
        from .tasksetup import load_setup

        setup = load_setup(args.setup)
    summary = run_simulation(
        args.object, args.target, duration=args.duration, seed=args.seed, out=args.out,
        misalign_deg=tuple(args.misalign), alignment=args.alignment, material=material,
        progress=not (args.no_progress or args.json), video=not args.no_video, setup=setup,
        loop=_loop_config(args), method=args.method, hand=args.hand, controller=args.controller,
        max_regrasps=args.max_regrasps, backend=args.backend,
    )
    if args.json:
        print(json.dumps(summary))
    else:
        cfg = summary["config"]
        spread = f", spread {cfg['spread_deg']:.1f} deg" if "spread_deg" in cfg else ""
        print(f"grasp ({summary['method']}): hand yaw {cfg['yaw_deg']:.1f} deg{spread}"
              + ("; the finger paths miss the paper's contacts by "
                 + ", ".join(f"{k} {v:.1f}" for k, v in summary['alignment']['miss_mm'].items()) + " mm"
                 if "miss_mm" in summary["alignment"] else ""))
        grasps = summary.get("grasps") or []
        if len(grasps) > 1:
            print(f"regrasps: {len(grasps) - 1}; the grasps' configurations: "
                  + "; ".join(", ".join(f"{k} {v:.1f}" for k, v in g["config"].items()) for g in grasps))
        print(f"stop: {summary['stop_reason']} ({summary['stop_message']}) after {summary['sim_seconds']:.2f} s")
        errs = ", ".join(f"{k} {v:+.2f}" for k, v in summary["final_finger_errors"].items())
        print(f"global MSE {summary['initial_global_mse']:.1f} -> {summary['final_global_mse']:.1f} px^2 "
              f"(best {summary['best_global_mse']:.1f}), IoU {summary['final_iou']:.3f}; final errors {errs} px; "
              f"object moved {summary['final_drift_px']:.1f} px, turned {summary['final_rotation_deg']:+.1f} deg")
        print(f"real-time factor {summary['real_time_factor']:.2f} "
              f"({summary['sim_seconds']:.2f} s simulated in {summary['loop_wall_seconds']:.2f} s)")
        if summary["mujoco_warnings"]:
            print(f"MuJoCo reported {len(summary['mujoco_warnings'])} solver warnings (listed in summary.json)")
        if args.out:
            print(f"outputs written to {args.out}")
    return _exit_code(summary)


def cmd_setup(args):
    import os

    from .segmentation import read_image
    from .setup_gui import SetupSession, SetupWindow

    if (args.image is None) == (args.camera is None):
        raise InvalidInput("give an IMAGE or --camera SOURCE (one of them)")
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise InvalidInput("'shapegrasp setup' opens a window and there is no display: run it on a desktop, "
                           "or under xvfb-run")
    if args.image is not None:
        image = read_image(args.image)
    else:
        from .cameras import open_camera

        with open_camera(args.camera) as cam:
            image = cam.read()[1]
    import matplotlib

    matplotlib.use("TkAgg")
    import matplotlib.pyplot as plt

    session = SetupSession(image, image_ref=args.image, camera=args.camera)
    window = SetupWindow(session, args.output)
    plt.show()
    if window.saved and not window.unsaved:
        print(f"setup written to {window.saved}")
        return EXIT_OK
    if window.saved:
        print(f"setup written to {window.saved}, but the window was closed with later changes unsaved",
              file=sys.stderr)
    else:
        print("closed without saving (press s to save)", file=sys.stderr)
    return EXIT_NOT_SAVED


def cmd_hand_emulator(args):
    import time

    from .drivers.emulator import HandEmulator

    if not (math.isfinite(args.time_scale) and args.time_scale >= 0):
        raise InvalidInput(f"--time-scale must be a number >= 0 (0: instant), got {args.time_scale:g}")
    emu = HandEmulator(time_scale=args.time_scale, contact_counts=args.contact)
    emu.fault = args.fault
    with emu:
        print(emu.device, flush=True)
        print(f"shapegrasp: emulated BH8-262 on {emu.device} (9600 baud); open it with --hand bh262:{emu.device}; "
              "Ctrl-C stops", file=sys.stderr, flush=True)
        deadline = time.monotonic() + args.seconds if args.seconds > 0 else None
        try:
            while deadline is None or time.monotonic() < deadline:
                time.sleep(0.1)
        except KeyboardInterrupt:
            pass
    return EXIT_OK


def _exit_code(summary):
    """A run's exit status: ``EXIT_INTERRUPTED`` when it was stopped before its end, ``EXIT_FAULT`` when its
    hand or camera failed, else ``EXIT_OK`` (whatever the shape reached: the summary says)."""
    reason = summary.get("stop_reason")
    return EXIT_INTERRUPTED if reason == "interrupted" else EXIT_FAULT if reason in FAULTS else EXIT_OK


def _confirm(prompt):
    """Wait for Enter, the prompt on stderr (stdout may be --json's); EOFError when the input has ended."""
    print(prompt, end="", file=sys.stderr, flush=True)
    if not sys.stdin.readline():
        print(file=sys.stderr)
        raise EOFError
    return ""


def cmd_run(args):
    from .robot import run_at_robot
    from .tasksetup import load_setup

    if not args.dry_run and not args.hand:
        raise InvalidInput("--hand is needed (e.g. bh262:/dev/ttyUSB0), or --dry-run for the emulator")
    if args.dry_run and args.hand:
        raise InvalidInput(f"--dry-run runs on the emulated hand, so --hand {args.hand} would be ignored: give one "
                           "of them")
    setup = load_setup(args.setup) if args.setup else None
    say = (lambda text: print(text, file=sys.stderr)) if args.json else print
    summary = run_at_robot(args.camera, args.hand, setup=setup, point=args.point, target=args.target, roi=args.roi,
                           out=args.out, duration=args.duration, dry_run=args.dry_run, assume_yes=args.yes,
                           emulator_time_scale=args.emulator_time_scale, say=say, loop=_loop_config(args),
                           px_per_mm=args.px_per_mm, method=args.method, confirm=_confirm)
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"stop: {summary['stop_reason']} ({summary['stop_message']}) after {summary['sim_seconds']:.2f} s, "
              f"{summary['frames']} frames")
        final = summary["final_global_mse"]
        print(f"global MSE {summary['initial_global_mse']:.1f} -> "
              + (f"{final:.1f} px^2" if final is not None else "no frame logged"))
        if args.out:
            print(f"outputs written to {args.out}")
    return _exit_code(summary)


def cmd_replay(args):
    from .experiment import replay

    summary = replay(args.log, args.out)
    if args.repair and summary["recovered"]:
        from .recording import repair

        summary["repaired_to"] = str(repair(args.log))
    if args.json:
        print(json.dumps(summary))
    else:
        state = "recovered from an unclosed log (the run was killed)" if summary["recovered"] else "closed log"
        print(f"{args.log}: {state}; {summary['frames']} frames, {summary['sim_seconds']:.2f} s; "
              f"stop: {summary['stop_reason']}")
        final = summary["final_global_mse"]
        print(f"global MSE {summary['initial_global_mse']:.1f} -> "
              + (f"{final:.1f} px^2" if final is not None else "no frame logged"))
        if "repaired_to" in summary:
            print(f"closed copy written to {summary['repaired_to']}")
        if args.out:
            print(f"outputs written to {args.out}")
    return EXIT_OK


def cmd_bench(args):
    import os
    import shlex

    from .bench import make_tasks, run_bench, write_report
    from .bench.report import bench_command, markdown_table

    if not 0 < args.duration <= 600:
        raise InvalidInput(f"--duration must be in (0, 600] seconds, got {args.duration:g}")
    if not 1 <= args.tasks <= 100000:
        raise InvalidInput(f"--tasks must be in [1, 100000], got {args.tasks}")
    workers = args.workers if args.workers is not None else max(1, min(2, os.cpu_count() or 1))
    if workers < 1:
        raise InvalidInput(f"--workers must be a positive integer, got {workers}")
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    executor = "scheduler" if args.scheduler else "dask" if args.dask else "process"
    tasks = make_tasks(args.tasks, seed=args.seed)
    records = run_bench(tasks, methods, args.out, seed=args.seed, backend=args.backend, executor=executor,
                        workers=workers, scheduler=args.scheduler, resume=args.resume, duration=args.duration,
                        max_regrasps=args.max_regrasps, regrasp_on=args.regrasp_on,
                        error_window_mm=args.error_window_mm, progress=not args.no_progress)
    where = f"--scheduler {shlex.quote(args.scheduler)}" if args.scheduler else "--dask" if args.dask else ""
    # the trials' settings from their records; the executor (wall times only) is this invocation's
    command = bench_command(records, args.out, " ".join(filter(None, [f"--workers {workers}", where,
                                                                      "--resume" if args.resume else ""])))
    report = write_report(records, args.out, command=command)
    print(markdown_table(records))
    print(f"{len(records)} trials in {os.path.join(args.out, 'results.jsonl')}; report: {report}")
    return EXIT_OK


def example_paths():
    """The bundled example image and target (see examples/make_example_data.py)."""
    from importlib.resources import files

    data = files("shapegrasp") / "data"
    return data / "sponge.png", data / "sponge_target.json"


def cmd_select(args):
    from .segmentation import extract_object, read_image
    from .selection import select_grasp

    from .shapes import parse_target

    image = read_image(args.image)
    seg = {k: v for k, v in (("hue_tol", args.hue_tol), ("sat_tol", args.sat_tol), ("val_tol", args.val_tol))
           if v is not None}
    selection = {"hand": args.hand, "step_deg": args.step_deg, "tolerance_deg": args.tolerance_deg,
                 "min_spread_deg": args.min_spread_deg, "method": args.method}
    if args.method == "reach":
        selection |= {"px_per_mm": args.px_per_mm, "palm_center": args.palm}
    setup = None
    if args.setup:
        from .tasksetup import load_setup

        setup = load_setup(args.setup)
        seg |= setup.segmentation
        selection |= setup.selection
    point = args.point or (setup.point if setup else None)
    roi = args.roi or (setup.roi if setup else None)
    if point is None:
        raise InvalidInput("--point X,Y (or a --setup file) is needed")
    if args.target is None and setup is None:
        raise InvalidInput("--target (or a --setup file) is needed")
    region = extract_object(image, point, roi=roi, **seg)
    desired = parse_target(args.target, region.contour, region.centroid) if args.target is not None else setup.desired
    grasp = select_grasp(region.contour, desired, center=region.centroid, **selection)
    if setup is not None:  # the grasp the user picked in the setup window, if not the best
        from .tasksetup import chosen_grasp

        grasp = chosen_grasp(setup, grasp)
    if args.out:
        from .plotting import write_selection_figures

        write_selection_figures(args.out, grasp, image, region.contour, desired)
    result = grasp.to_dict()
    result["object"] = {"area_px": region.area, "touches_border": region.touches_border}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"centre ({grasp.center[0]:.1f}, {grasp.center[1]:.1f}) px, {len(grasp.candidate_theta_deg)} peaks of D "
              f"(the paper's candidates), {grasp.valid_grasps} valid grasps")
        if grasp.method == "reach":
            cfg = ", ".join(f"{k} {v:.1f}" for k, v in grasp.config.items())
            print(f"grasp ({grasp.method}): {cfg}; predicted global error reduction {grasp.predicted_reduction:.1f} "
                  f"px^2 (of {float((grasp.difference ** 2).mean()):.1f}), imbalance {grasp.balance['imbalance']:.2f}")
        else:
            print(f"grasp ({grasp.method}): theta_c {grasp.theta_c_deg:g} deg, phi {grasp.phi_deg:g} deg, "
                  f"total delta-r {grasp.total_delta_r:.1f} px")
        for f in grasp.fingers:
            push = f.push_px if f.push_px is not None else f.delta_r
            note = " (its target lies outside the object: it only touches it)" if push < 0 else ""
            print(f"  {f.name}: theta {f.theta_deg:.1f} deg, push {push:.1f} px from "
                  f"({f.contact[0]:.0f}, {f.contact[1]:.0f}) to ({f.target[0]:.0f}, {f.target[1]:.0f}){note}")
        print("hand: " + ", ".join(f"{k} {v:g}" for k, v in grasp.commands.items()))
        if args.out:
            print(f"figures written to {args.out}")
    return EXIT_OK


LIST_OPTIONS = ("--palm", "--point", "--roi", "--contact", "--gains", "--misalign")  # comma-separated numbers


def _join_negative_lists(argv):
    """``--misalign -20,0,0`` as ``--misalign=-20,0,0``: argparse would take a value that starts with '-' and
    holds a comma for an option, and say the option has no value."""
    out = []
    for arg in argv:
        if out and out[-1] in LIST_OPTIONS and re.fullmatch(r"-[0-9.].*,.*", arg):
            out[-1] = f"{out[-1]}={arg}"
        else:
            out.append(arg)
    return out


def _takes_json(argv):
    """Whether the command `argv` names has a ``--json`` option (``setup``, ``bench`` and ``hand-emulator``
    have none)."""
    return next((a for a in argv if a in COMMANDS), None) in JSON_COMMANDS


def main(argv=None):
    import logging

    # MuJoCo's solver notes go to the summary ("mujoco_warnings"), not the terminal
    logging.getLogger("shapegrasp.mujoco").setLevel(logging.ERROR)
    parser = build_parser()
    argv = _join_negative_lists(sys.argv[1:] if argv is None else list(argv))
    try:
        args = parser.parse_args(argv)
        if getattr(args, "out", None) is not None and not str(args.out).strip():
            parser.error("--out must name a folder, got ''")
    except _UsageExit as exc:
        if _takes_json(argv) and any(len(a) > 3 and "--json".startswith(a) for a in argv):
            # --json (or argparse's --js, --jso): a script reading --json gets an object for a usage error too
            print(json.dumps({"error": exc.line.split(": error: ", 1)[-1], "exit": exc.code}))
        raise
    message = None
    if args.command in COMPILING_COMMANDS and not kernels.cached():  # a fresh install: say why nothing shows
        print("shapegrasp: compiling the selection's kernels for this machine, once (15-20 s)...", file=sys.stderr)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            code = args.run(args)
        except NoValidGrasp as exc:
            message, code = f"shapegrasp: {exc} [reason: {exc.reason}]", EXIT_NO_GRASP
        except (ShapeGraspError, InvalidInput) as exc:
            message, code = f"shapegrasp: error: {exc}", EXIT_BAD_INPUT
        except KeyboardInterrupt:
            message, code = "shapegrasp: interrupted", EXIT_INTERRUPTED
        except BrokenPipeError:  # stdout closed early (| head): not an error of ours
            sys.stderr.close()
            return EXIT_OK
    if not message:  # on an error, its one line says it all
        for w in caught:
            print(f"shapegrasp: warning: {w.message}", file=sys.stderr)
    if message:
        print(message, file=sys.stderr)
        if getattr(args, "json", False):  # a script reading --json gets an object either way
            print(json.dumps({"error": message.removeprefix("shapegrasp: ").removeprefix("error: "), "exit": code}))
    return code


if __name__ == "__main__":
    sys.exit(main())
