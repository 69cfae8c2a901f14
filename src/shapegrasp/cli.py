"""The ``shapegrasp`` command line.

Exit codes: 0 success, 2 bad input or usage (one line on stderr), 3 no
valid grasp (with the reason), 1 an internal error (a bug: please report).
"""

import argparse
import json
import sys
import warnings

from . import __version__, hands
from .errors import InvalidInput, NoValidGrasp, ShapeGraspError
from .selection import METHODS

EXIT_OK, EXIT_BAD_INPUT, EXIT_NO_GRASP = 0, 2, 3


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors on one line."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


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


def _roi(text):
    return _pair(text, "--roi", 4)


def _add_selection_options(p):
    p.add_argument("--step-deg", type=float, default=1.0, help="angular grid step, dividing 360 (default 1)")
    p.add_argument("--tolerance-deg", type=float, default=2.0, help="Algorithm 1 tolerance (default 2)")
    p.add_argument("--min-spread-deg", type=float, default=90.0, help="smallest phi kept (default 90)")
    p.add_argument("--method", choices=METHODS, default="paper")
    p.add_argument("--hand", choices=hands.names(), default="barrett")


def build_parser():
    parser = _Parser(prog="shapegrasp", description="Choose where robot fingers should squeeze a soft object.")
    parser.add_argument("--version", action="version", version=f"shapegrasp {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("select", help="select a grasp from an image and a desired contour")
    p.add_argument("image", help="camera image (any format OpenCV reads)")
    p.add_argument("--point", type=_point, required=True, metavar="X,Y", help="a point on the object, image pixels")
    p.add_argument("--target", required=True, help="desired contour: JSON [[x, y], ...] or a mask image")
    p.add_argument("--roi", type=_roi, metavar="X,Y,W,H", help="crop, image pixels")
    p.add_argument("--hue-tol", type=int, default=10, help="hue tolerance, OpenCV units 0-90 (default 10)")
    p.add_argument("--sat-tol", type=int, default=80, help="saturation tolerance 0-255 (default 80)")
    p.add_argument("--val-tol", type=int, default=80, help="value tolerance 0-255 (default 80)")
    _add_selection_options(p)
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--out", metavar="DIR", help="write Fig. 4 and Fig. 5 into DIR")
    p.set_defaults(run=cmd_select)

    p = sub.add_parser("demo", help="run the main job on built-in defaults")
    p.add_argument("--out", metavar="DIR", default="out", help="output folder (default out)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(run=cmd_demo)
    return parser


def example_paths():
    """The bundled example image and target (see examples/make_example_data.py)."""
    from importlib.resources import files

    data = files("shapegrasp") / "data"
    return data / "sponge.png", data / "sponge_target.json"


def cmd_demo(args):
    image, target = example_paths()
    args = build_parser().parse_args(
        ["select", str(image), "--point", "322,236", "--target", str(target), "--out", args.out]
        + (["--json"] if args.json else [])
    )
    return cmd_select(args)


def cmd_select(args):
    from .contours import load_contour
    from .segmentation import extract_object, read_image
    from .selection import select_grasp

    image = read_image(args.image)
    region = extract_object(
        image, args.point, roi=args.roi, hue_tol=args.hue_tol, sat_tol=args.sat_tol, val_tol=args.val_tol
    )
    desired = load_contour(args.target)
    grasp = select_grasp(
        region.contour,
        desired,
        center=region.centroid,
        hand=args.hand,
        step_deg=args.step_deg,
        tolerance_deg=args.tolerance_deg,
        min_spread_deg=args.min_spread_deg,
        method=args.method,
    )
    if args.out:
        from .plotting import write_selection_figures

        write_selection_figures(args.out, grasp, image, region.contour, desired)
    result = grasp.to_dict()
    result["object"] = {"area_px": region.area, "touches_border": region.touches_border}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"centre ({grasp.center[0]:.1f}, {grasp.center[1]:.1f}) px, {len(grasp.candidate_theta_deg)} candidates, "
              f"{grasp.valid_grasps} valid grasps")
        print(f"grasp: theta_c {grasp.theta_c_deg:g} deg, phi {grasp.phi_deg:g} deg, "
              f"total delta-r {grasp.total_delta_r:.1f} px")
        for f in grasp.fingers:
            print(f"  {f.name}: theta {f.theta_deg:g} deg, push {f.delta_r:.1f} px from "
                  f"({f.contact[0]:.0f}, {f.contact[1]:.0f}) to ({f.target[0]:.0f}, {f.target[1]:.0f})")
        print("hand: " + ", ".join(f"{k} {v:g}" for k, v in grasp.commands.items()))
        if args.out:
            print(f"figures written to {args.out}")
    return EXIT_OK


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    message = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            code = args.run(args)
        except NoValidGrasp as exc:
            message, code = f"shapegrasp: {exc} [reason: {exc.reason}]", EXIT_NO_GRASP
        except (ShapeGraspError, InvalidInput) as exc:
            message, code = f"shapegrasp: error: {exc}", EXIT_BAD_INPUT
        except KeyboardInterrupt:
            message, code = "shapegrasp: interrupted", 130
        except BrokenPipeError:  # stdout closed early (| head): not an error of ours
            sys.stderr.close()
            return EXIT_OK
    for w in caught:
        print(f"shapegrasp: warning: {w.message}", file=sys.stderr)
    if message:
        print(message, file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
