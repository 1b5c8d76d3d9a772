"""``crackscale predict``: N from a fitted collapse for new inputs, or the input giving an N."""

from __future__ import annotations

import sys

HELP = "predict N (with its interval) from a fitted collapse, or solve for one input"

DESCRIPTION = """\
Evaluate the fitted scaling law N = C delta_hat^(2/3) Phi^-(2m/3+2/9) H_eff^(4/3) at new
inputs, with delta_hat = delta_wet/R_wet and H_eff = H/F_fr exactly as the run tables
define them (F_fr: reduced substrate friction, default 0.02 as in the experiments).

The interval of N combines the fit's C interval with the inputs' uncertainties, given
as VALUE±ERR or VALUE+-ERR (one standard deviation); a second interval is for one new
packing and adds the fit's scatter about the law (tau). With --solve NAME --target-n N
the law is inverted for that one input (all others given).

--fit takes a collapse JSON ('crackscale collapse --json > fit.json'), reproduce's
collapse.json (several fits: --fit-key picks one; default 'all', else 'images', else
'simulations'), or a run table to fit on the spot (.csv/.parquet: run-table columns, or
Phi, delta_wet_um, R_wet_um, H [, F_fr] and N). Inputs outside the fitted range warn.

examples:
  crackscale predict --fit fit.json --phi 2 --delta-wet-um 3 --r-wet-um 60 --height 8
  crackscale predict --fit fit.json --phi 2+-0.1 --delta-wet-um 3+-0.3 --r-wet-um 60 \\
      --height 8 --friction 0.02
  crackscale predict --fit out/collapse.json --fit-key images --phi 2 \\
      --delta-wet-um 3 --r-wet-um 60 --solve height --target-n 100
"""

#: CLI option -> predict() input name.
_OPTIONS = (("--phi", "phi", "shrinkability Phi = R_wet^3/R_dry^3"),
            ("--delta-wet-um", "delta_wet_um", "wet capillary bridge extent delta_wet [um]"),
            ("--r-wet-um", "r_wet_um", "wet bead radius R_wet [um]"),
            ("--height", "height", "packing height H [bead monolayers]"),
            ("--friction", "friction", "reduced substrate friction F_fr (default 0.02)"),
            ("--delta-hat", "delta_hat", "delta_hat directly (instead of delta_wet, R_wet)"),
            ("--h-eff", "H_eff", "H_eff directly (instead of height, friction)"))


def add_arguments(p) -> None:
    p.add_argument("--fit", required=True, metavar="FILE",
                   help="collapse JSON, reproduce's collapse.json, or a run table to fit")
    p.add_argument("--fit-key", metavar="NAME",
                   help="which fit of a file holding several (reproduce: all, images, "
                        "simulations, ordered, disordered)")
    g = p.add_argument_group("inputs (each VALUE or VALUE±ERR / VALUE+-ERR)")
    for flag, _, text in _OPTIONS:
        g.add_argument(flag, metavar="X", help=text)
    g = p.add_argument_group("inverting the law")
    g.add_argument("--solve", metavar="NAME",
                   choices=[o[1] for o in _OPTIONS] + [o[0][2:] for o in _OPTIONS],
                   help="input to solve for: phi, delta_wet_um, r_wet_um, height, friction, "
                        "delta_hat or H_eff")
    g.add_argument("--target-n", metavar="N", help="the N wanted (VALUE or VALUE±ERR)")
    p.add_argument("--level", type=float, default=None,
                   help="confidence level of the intervals (default the fit's)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")


def run(args) -> int:
    import warnings

    from compare._cliutil import print_json
    from compare.prediction import predict

    inputs = {name: getattr(args, flag[2:].replace("-", "_"))
              for flag, name, _ in _OPTIONS if getattr(args, flag[2:].replace("-", "_")) is not None}
    solve = args.solve
    if solve is not None:
        solve = {o[0][2:]: o[1] for o in _OPTIONS}.get(solve, solve)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # printed below, once, from the result
        res = predict(args.fit, level=args.level, fit_key=args.fit_key, solve=solve,
                      target_n=args.target_n, **inputs)
    for w in res.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if args.json:
        print_json(res.to_dict())
    else:
        print(res.text())
    return 0
