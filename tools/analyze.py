"""`sepahrs analyze [--json]`: the paper's (17) as numbers.

For each scheme and attitude form, the sensitivity of the corrected tilt and
heading to a unit magnetometer error (degrees per uT) and a unit accelerometer
error (degrees per m/s^2) over one correction step, at a given attitude with
perfect sensors, from the generated Jacobian kernels (generated/python/analysis.py).
A sensitivity is the largest singular value of the Jacobian: the worst direction
of a unit error.
"""
import json

import numpy as np

from sepahrs.generated.python import analysis
from sepahrs.generated.python.filter import sepahrs_dcm_from_euler, sepahrs_quaternion_from_dcm
from sepahrs.runtime.params import SCHEMES_OF_FORM

# (scheme, form) of every scheme of the paper's forms (the heading-offset form is the filter's quaternion with the
# magnetometer's turns kept apart: its correction is the quaternion's orthogonal one).
PAPER_FORMS = ("dcm", "quaternion")
SCHEMES = tuple((scheme, form) for form in PAPER_FORMS for scheme in SCHEMES_OF_FORM[form])


def add_arguments(parser):
    parser.add_argument("--heading", type=float, default=30.0, help="heading A, deg (default 30)")
    parser.add_argument("--pitch", type=float, default=10.0, help="pitch, deg (default 10)")
    parser.add_argument("--roll", type=float, default=20.0, help="roll, deg (default 20)")
    parser.add_argument("--gain-acc", type=float, default=0.1, help="k in K_a = k I (default 0.1)")
    parser.add_argument("--gain-mag", type=float, default=0.1, help="k in K_m = k I (default 0.1)")
    parser.add_argument("--H", type=float, default=18.964, help="horizontal field, uT (default 18.964, Kyiv)")
    parser.add_argument("--Z", type=float, default=-46.962, help="vertical (up) field, uT (default -46.962)")
    parser.add_argument("--g", type=float, default=9.8, help="gravity, m/s^2 (default 9.8)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def _spectral_norm_deg(jacobian):
    return float(np.degrees(np.linalg.norm(jacobian, 2)))


def sensitivities(scheme, form, C, K_a, K_m, g, H, Z):
    """{tilt_per_mag, heading_per_mag, tilt_per_acc, heading_per_acc} in degrees per unit."""
    acc, mag = g * C[:, 2], C @ np.array([0.0, H, Z])
    attitude = C if form == "dcm" else sepahrs_quaternion_from_dcm(C)
    sensitivity = getattr(analysis, f"sepahrs_sensitivity_{form}_{scheme}")
    up_per_acc, up_per_mag, heading_per_acc, heading_per_mag = sensitivity(attitude, acc, mag, K_a, K_m, g, H, Z)
    return {
        "tilt_per_mag": _spectral_norm_deg(up_per_mag),
        "heading_per_mag": _spectral_norm_deg(heading_per_mag),
        "tilt_per_acc": _spectral_norm_deg(up_per_acc),
        "heading_per_acc": _spectral_norm_deg(heading_per_acc),
    }


def closed_form_tilt_per_mag(scheme, form, C, K_m, H, Z):
    """(17): zero for the separated schemes; the closed-form Jacobian for `unseparated`."""
    if scheme != "unseparated":
        return 0.0
    if form == "dcm":
        return _spectral_norm_deg(analysis.sepahrs_dcm_up_per_mag_closed_form(C, K_m, Z))
    q = sepahrs_quaternion_from_dcm(C)
    return _spectral_norm_deg(analysis.sepahrs_quaternion_up_per_mag_closed_form(q, K_m, H, Z))


def main(args):
    C = sepahrs_dcm_from_euler(np.radians([args.heading, args.pitch, args.roll]))
    K_a, K_m = args.gain_acc * np.eye(3), args.gain_mag * np.eye(3)
    table = {f"{s}/{f}": sensitivities(s, f, C, K_a, K_m, args.g, args.H, args.Z) for s, f in SCHEMES}
    if args.json:
        print(json.dumps({"schemes": table}, indent=2))
        return 0
    print(f"One correction step at heading {args.heading:g} deg, pitch {args.pitch:g} deg, roll {args.roll:g} deg; "
          f"K_a = {args.gain_acc:g} I, K_m = {args.gain_mag:g} I; H = {args.H:g} uT, Z = {args.Z:g} uT, g = {args.g:g}")
    print(f"{'scheme':24s} {'tilt/mag':>12s} {'(17) closed':>12s} {'heading/mag':>12s} {'tilt/acc':>12s} {'heading/acc':>12s}")
    print(f"{'':24s} {'deg/uT':>12s} {'deg/uT':>12s} {'deg/uT':>12s} {'deg/(m/s2)':>12s} {'deg/(m/s2)':>12s}")
    for (s, f), (name, row) in zip(SCHEMES, table.items()):
        closed = closed_form_tilt_per_mag(s, f, C, K_m, args.H, args.Z)
        print(f"{name:24s} {row['tilt_per_mag']:12.6g} {closed:12.6g} {row['heading_per_mag']:12.6g} "
              f"{row['tilt_per_acc']:12.6g} {row['heading_per_acc']:12.6g}")
    return 0
