"""Predictions from a fitted collapse: ``N`` for new inputs, or the input that gives a target ``N``.

The law is the collapse's own (:mod:`compare.fit`), with its theory exponents and the
fitted ``C``::

    N = C * delta_hat**(2/3) * Phi**-(2m/3 + 2/9) * H_eff**(4/3)

and the experiment's inputs enter through exactly the variables of the run tables
(:func:`compare.tables.experiment_row`): ``delta_hat = delta_wet / R_wet`` and
``H_eff = H / F_fr`` (``H`` in bead monolayers, ``F_fr`` the reduced substrate
friction, default 0.02 as in the experiments). ``delta_hat`` and ``H_eff`` may be given
directly instead (simulation users: ``H_eff = 1/friction``).

Intervals, all at the confidence ``level`` (default: the fit's), in log space:

- from ``C``: the fit's interval ``C_ci`` is ``ln C +- t se``, Student t with
  ``n_points - 1`` degrees of freedom, which gives ``se``;
- from the inputs: a value given as ``x +- s`` (one standard deviation) adds
  ``(e s/x)**2`` to the log variance, ``e`` its exponent; these add up as independent
  normal errors (first order), with the normal quantile ``z``;
- the two half-widths add in quadrature: ``h = sqrt((t se)**2 + (z s_in)**2)`` (exact
  when both are normal; a close, slightly conservative approximation for few rows).

``N_ci`` is the interval of the law at these inputs (what the fit knows about the mean
``N``). ``N_pi`` is the interval for one new packing: it adds the fit's scatter about
the law, ``tau`` (``t sqrt(se**2 + tau**2)``; exact for an unweighted fit with normal
scatter).

Inverting (``solve=``): with every other input and a target ``N`` (optionally
``+- s``) the law gives the missing one in closed form; its interval carries the same
terms divided by that input's exponent.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
from scipy import stats

#: Inputs ``predict`` understands: name -> (collapse variable, sign of its exponent).
#: ``delta_hat = delta_wet_um / r_wet_um``; ``H_eff = height / friction``.
INPUTS = {
    "phi": ("Phi", +1), "delta_wet_um": ("delta_hat", +1), "r_wet_um": ("delta_hat", -1),
    "height": ("H_eff", +1), "friction": ("H_eff", -1),
    "delta_hat": ("delta_hat", +1), "H_eff": ("H_eff", +1),
}
#: Other spellings accepted (run-table and metadata names).
ALIASES = {"Phi": "phi", "delta_wet": "delta_wet_um", "R_wet_um": "r_wet_um",
           "R_wet": "r_wet_um", "r_wet": "r_wet_um", "H": "height", "F_fr": "friction",
           "f_fr": "friction", "h_eff": "H_eff"}
#: Which fit of a file holding several (``reproduce``'s collapse.json), in this order.
FIT_KEYS = ("all", "images", "simulations")


@dataclass(frozen=True)
class Uncertain:
    """A value with a standard uncertainty (``err = 0``: exact)."""

    value: float
    err: float = 0.0

    def __str__(self) -> str:
        return f"{self.value:.6g}" + (f"±{self.err:.3g}" if self.err else "")


def parse_uncertain(text, *, name: str = "value") -> Uncertain:
    """``2``, ``"2"``, ``"2±0.1"``, ``"2+-0.1"``, ``(2, 0.1)`` or an :class:`Uncertain`.

    Raises
    ------
    ValueError
        Not a number, not finite, or a negative uncertainty.
    """
    if isinstance(text, Uncertain):
        v, e = text.value, text.err
    elif isinstance(text, (tuple, list)) and len(text) == 2:
        v, e = text
    elif isinstance(text, str):
        bits = text.replace("+/-", "±").replace("+-", "±").split("±")
        if len(bits) > 2:
            raise ValueError(f"{name} must be a number or VALUE±ERR, got {text!r}")
        v, e = bits[0], bits[1] if len(bits) == 2 else 0.0
    else:
        v, e = text, 0.0
    try:
        v, e = float(v), float(e)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or VALUE±ERR (also VALUE+-ERR), "
                         f"got {text!r}") from None
    if not (math.isfinite(v) and math.isfinite(e)) or e < 0:
        raise ValueError(f"{name} must be finite with a non-negative uncertainty, got {text!r}")
    return Uncertain(v, e)


# ----------------------------------------------------------------------------- fits

def load_fit(fit, *, key: str | None = None) -> dict:
    """The collapse-fit dict (``CollapseFit.to_dict()`` keys) from any accepted form.

    Parameters
    ----------
    fit : CollapseFit, WindowedFit, dict, str or Path
        A fit; its ``to_dict()``; a JSON file of one (``crackscale collapse --json``)
        or of several (``reproduce``'s ``collapse.json``, keyed by name); or a run
        table (``.csv``/``.parquet``: run-table columns, or the experiment's own
        ``Phi``, ``delta_wet_um``, ``R_wet_um``, ``H`` [, ``F_fr``] and ``N``), which is
        collapsed here (rows with a false ``fitted`` column left out).
    key : str, optional
        Which fit of a file of several (default the first of :data:`FIT_KEYS` present).

    Raises
    ------
    FileNotFoundError, ValueError
        Missing file; not a fit or table; unknown ``key``.
    """
    from compare.fit import CollapseFit
    from compare.window import WindowedFit

    if isinstance(fit, (CollapseFit, WindowedFit)):  # a windowed fit gives its headline
        return fit.to_dict()
    if isinstance(fit, (str, Path)):
        path = Path(fit)
        if not path.is_file():
            raise FileNotFoundError(f"no fit file at {path}")
        if path.suffix.lower() in (".csv", ".parquet", ".pq"):
            return _fit_table(path)
        try:
            fit = json.loads(path.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path.name} is not a collapse JSON file ({exc})") from None
        where = path.name
    else:
        where = "the fit"
    if not isinstance(fit, dict):
        raise ValueError(f"{where} is not a collapse fit (a CollapseFit, its to_dict(), "
                         "a collapse JSON file or a run table)")
    if "C" not in fit:
        fits = {k: v for k, v in fit.items() if isinstance(v, dict) and "C" in v}
        if not fits:
            raise ValueError(f"{where} holds no collapse fit (no 'C' key)")
        if key is None:
            key = next((k for k in FIT_KEYS if k in fits), next(iter(fits)))
        if key not in fits:
            raise ValueError(f"{where} has no fit {key!r}; it has {', '.join(fits)}")
        fit = dict(fits[key], fit_key=key)
    elif key is not None:
        raise ValueError(f"{where} holds a single fit; do not name one ({key!r})")
    for k in ("C", "C_ci", "n_points"):
        if k not in fit:
            raise ValueError(f"{where} lacks the collapse key {k!r}")
    return fit


def _fit_table(path: Path) -> dict:
    from compare.fit import collapse
    from compare.rows import EXPERIMENT_FRICTION, _META_ALIASES

    try:
        df = pd.read_parquet(path) if path.suffix.lower() != ".csv" else pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path.name} is not a readable table: "
                         f"{' '.join(str(exc).split())}") from None
    for canon, names in _META_ALIASES.items():  # the metadata table's spellings
        have = next((n for n in names if n in df.columns), None)
        if have is not None and canon not in df.columns:
            df[canon] = df[have]
    if "delta_hat" not in df and {"delta_wet_um", "R_wet_um"} <= set(df.columns):
        df["delta_hat"] = df["delta_wet_um"] / df["R_wet_um"]  # as experiment_row
    if "H_eff" not in df and "H" in df:
        f_fr = df["F_fr"] if "F_fr" in df else EXPERIMENT_FRICTION
        df["H_eff"] = df["H"] / f_fr
    missing = [c for c in ("Phi", "delta_hat", "H_eff", "N") if c not in df]
    if missing:
        raise ValueError(f"{path.name} lacks {', '.join(missing)}: a table to fit needs Phi, N "
                         "and delta_hat (or delta_wet_um, R_wet_um) and H_eff (or H, F_fr)")
    if "fitted" in df:
        df = df[df["fitted"].fillna(True).astype(bool).to_numpy()]
    m = float(df["m"].dropna().iloc[0]) if "m" in df and df["m"].notna().any() else 9 / 4
    return dict(collapse(df.reset_index(drop=True), m=m, n_boot=0).to_dict(),
                source=str(path))


# ----------------------------------------------------------------------------- results

@dataclass
class Prediction:
    """Result of :func:`predict`.

    Attributes
    ----------
    N : float
        ``N`` of the law at the inputs (the target, when solving).
    N_ci, N_pi : (float, float)
        Interval of the law's ``N`` (from ``C`` and the inputs' uncertainties), and for
        one new packing (adding the fit's scatter ``tau``); module docstring.
    level : float
        Confidence level of the intervals.
    variables : dict
        ``delta_hat``, ``Phi``, ``H_eff`` used, each ``(value, standard uncertainty)``.
    inputs : dict
        The inputs as given (name -> :class:`Uncertain`), the solved one included.
    solved : str or None
        The input solved for; then ``value`` and ``value_ci`` give it.
    value, value_ci : float, (float, float)
        The solved input and its interval (NaN when nothing was solved).
    C, C_ci, m, tau, n_points : from the fit.
    warnings : list of str
        Inputs outside the fitted range, missing range information, ...
    """

    N: float
    N_ci: tuple
    N_pi: tuple
    level: float
    variables: dict
    inputs: dict
    C: float
    C_ci: tuple
    m: float
    tau: float
    n_points: int
    solved: str | None = None
    value: float = math.nan
    value_ci: tuple = (math.nan, math.nan)
    fit_key: str | None = None
    warnings: list = field(default_factory=list)

    def to_dict(self) -> dict:
        """Plain JSON-ready dict of the result."""
        return {"N": self.N, "N_ci": list(self.N_ci), "N_pi": list(self.N_pi),
                "level": self.level, "solved": self.solved, "value": self.value,
                "value_ci": list(self.value_ci),
                "inputs": {k: {"value": u.value, "err": u.err} for k, u in self.inputs.items()},
                "variables": {k: {"value": v, "err": e} for k, (v, e) in self.variables.items()},
                "C": self.C, "C_ci": list(self.C_ci), "m": self.m, "tau": self.tau,
                "n_points": self.n_points, "fit_key": self.fit_key,
                "warnings": list(self.warnings)}

    def text(self) -> str:
        """A few lines for the terminal."""
        lv = f"{self.level:.0%}"
        lines = []
        if self.solved:
            lo, hi = self.value_ci
            lines.append(f"{self.solved} = {self.value:.4g}  [{lo:.4g}, {hi:.4g}]  ({lv} CI) "
                         f"for N = {self.inputs['target_n']}")
        else:
            lo, hi = self.N_ci
            plo, phi_ = self.N_pi
            lines.append(f"N = {self.N:.4g}  [{lo:.4g}, {hi:.4g}]  ({lv} CI of the law; one "
                         f"new packing: [{plo:.4g}, {phi_:.4g}])")
        v = self.variables
        lines.append("  delta_hat = {:.4g}, Phi = {:.4g}, H_eff = {:.4g}; C = {:.4g} "
                     "[{:.4g}, {:.4g}], m = {:g}, n = {}{}".format(
                         v["delta_hat"][0], v["Phi"][0], v["H_eff"][0], self.C, *self.C_ci,
                         self.m, self.n_points,
                         f", fit '{self.fit_key}'" if self.fit_key else ""))
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.text()


def _canon(name: str) -> str:
    n = ALIASES.get(name, name)
    if n not in INPUTS:
        raise ValueError(f"unknown input {name!r}; predict takes "
                         f"{', '.join(INPUTS)} (and target_n with solve=)")
    return n


def _law_inputs(inputs: dict) -> dict:
    """Check which inputs define the three variables; default the friction."""
    from compare.rows import EXPERIMENT_FRICTION

    have = set(inputs)
    if "phi" not in have:
        raise ValueError("predict needs phi (the shrinkability Phi = R_wet^3/R_dry^3)")
    if "delta_hat" in have and have & {"delta_wet_um", "r_wet_um"}:
        raise ValueError("give delta_hat or delta_wet_um with r_wet_um, not both")
    if "delta_hat" not in have and not {"delta_wet_um", "r_wet_um"} <= have:
        raise ValueError("predict needs delta_wet_um and r_wet_um (or delta_hat)")
    if "H_eff" in have and have & {"height", "friction"}:
        raise ValueError("give H_eff or height (with friction), not both")
    if "H_eff" not in have:
        if "height" not in have:
            raise ValueError("predict needs height (bead monolayers) or H_eff")
        inputs.setdefault("friction", Uncertain(EXPERIMENT_FRICTION))
    for k, u in inputs.items():
        if not u.value > 0:
            raise ValueError(f"{k} must be positive, got {u.value:g}")
    return inputs


def predict(fit, *, level: float | None = None, fit_key: str | None = None,
            solve: str | None = None, target_n=None, **inputs) -> Prediction:
    """``N`` from the fitted law at new inputs, or (``solve=``) the input giving ``target_n``.

    Parameters
    ----------
    fit : CollapseFit, dict, str or Path
        See :func:`load_fit` (a fit, its dict, collapse JSON, or a run table).
    level : float, optional
        Confidence level of the intervals (default the fit's).
    fit_key : str, optional
        Which fit of a file of several (``reproduce``'s ``collapse.json``: ``all``,
        ``images``, ``simulations``, ...).
    solve : str, optional
        Input to solve for (one of :data:`INPUTS`), from ``target_n``.
    target_n : float, str or (float, float), optional
        Target ``N`` (``"100±10"`` accepted) when solving.
    **inputs
        ``phi``, ``delta_wet_um``, ``r_wet_um`` [um], ``height`` [bead monolayers],
        ``friction`` (reduced ``F_fr``, default 0.02), or ``delta_hat`` / ``H_eff``
        directly. Each a number, ``"x±s"`` / ``"x+-s"``, or ``(x, s)``; ``s`` is one
        standard deviation.

    Returns
    -------
    Prediction

    Warns
    -----
    UserWarning
        An input (``delta_hat``, ``Phi`` or ``H_eff``) outside the range the fit was
        made on (also listed in ``Prediction.warnings``).

    Raises
    ------
    ValueError
        Unknown, missing, doubled or non-positive inputs; a bad level or fit.

    Examples
    --------
    >>> import pandas as pd
    >>> from compare.fit import collapse
    >>> t = pd.DataFrame({"Phi": [2., 4, 8, 2], "delta_hat": [.1, .1, .1, .05],
    ...                   "H_eff": [200., 200, 500, 400]})
    >>> t["N"] = 3.0 * t.delta_hat**(2/3) * t.Phi**(-(1.5 + 2/9)) * t.H_eff**(4/3)
    >>> p = predict(collapse(t, n_boot=0), phi=4, delta_hat=0.1, H_eff=200)
    >>> round(p.N / t.N[1], 9)
    1.0
    """
    from compare.fit import theory_exponents

    d = load_fit(fit, key=fit_key)
    lvl = float(d.get("level", 0.95)) if level is None else float(level)
    if not 0 < lvl < 1:
        raise ValueError(f"level must lie in (0, 1), got {level}")
    given = {}
    for k, v in inputs.items():
        c = _canon(k)
        if c in given:
            raise ValueError(f"input {c} given twice ({k})")
        given[c] = parse_uncertain(v, name=c)
    target = None
    if solve is not None:
        solve = _canon(solve)
        if solve in given:
            raise ValueError(f"{solve} is both given and to be solved for")
        if target_n is None:
            raise ValueError("solving needs target_n, the N wanted")
        target = parse_uncertain(target_n, name="target_n")
        if not target.value > 0:
            raise ValueError(f"target_n must be positive, got {target.value:g}")
        given[solve] = Uncertain(1.0)  # placeholder, so that the inputs check as complete
    elif target_n is not None:
        raise ValueError("target_n needs solve=, the input to solve for")
    given = _law_inputs(given)

    m = float(d.get("m", 9 / 4))
    th = theory_exponents(m)
    C = float(d["C"])
    C_ci = tuple(float(q) if q is not None else math.nan for q in d["C_ci"])
    n = int(d["n_points"])
    tau = d.get("tau")
    tau = float(tau) if tau is not None and math.isfinite(float(tau)) else 0.0
    # ln C +- t se at the fit's level; t with n - 1 degrees of freedom (one parameter)
    t_fit = float(stats.t.ppf(0.5 + float(d.get("level", 0.95)) / 2, n - 1)) if n > 1 else math.inf
    se = (math.log(C_ci[1] / C_ci[0]) / (2 * t_fit)
          if 0 < C_ci[0] <= C_ci[1] < math.inf and math.isfinite(t_fit) else math.inf)
    t = float(stats.t.ppf(0.5 + lvl / 2, n - 1)) if n > 1 else math.inf
    z = float(stats.norm.ppf(0.5 + lvl / 2))

    def exponent(name):  # exponent of an input in N
        var, sign = INPUTS[name]
        return sign * th[var]

    # ln N = ln C + sum_k e_k ln x_k; input log-variance sum_k (e_k s_k / x_k)**2
    known = {k: u for k, u in given.items() if k != solve}
    lin = math.log(C) + sum(exponent(k) * math.log(u.value) for k, u in known.items())
    var_in = sum((exponent(k) * u.err / u.value) ** 2 for k, u in known.items())
    hw_C = t * se
    value, value_ci = math.nan, (math.nan, math.nan)
    if solve is not None:
        e = exponent(solve)
        ln_v = (math.log(target.value) - lin) / e
        var_t = var_in + (target.err / target.value) ** 2
        h = math.sqrt(hw_C ** 2 + z ** 2 * var_t) / abs(e)
        value = math.exp(ln_v)
        value_ci = _exp_interval(ln_v, h)
        given[solve] = Uncertain(value)
        lnN, hN, hP = math.log(target.value), 0.0, 0.0
        N_ci = N_pi = (target.value, target.value)
    else:
        lnN = lin
        hN = math.sqrt(hw_C ** 2 + z ** 2 * var_in)
        hP = math.sqrt(t ** 2 * (se ** 2 + tau ** 2) + z ** 2 * var_in)
        N_ci, N_pi = _exp_interval(lnN, hN), _exp_interval(lnN, hP)
    variables = _variables(given)
    res = Prediction(N=math.exp(lnN), N_ci=N_ci, N_pi=N_pi, level=lvl, variables=variables,
                     inputs=dict(given, **({"target_n": target} if target else {})),
                     C=C, C_ci=C_ci, m=m, tau=tau, n_points=n, solved=solve, value=value,
                     value_ci=value_ci, fit_key=d.get("fit_key"))
    res.warnings.extend(_range_warnings(variables, d.get("ranges")))
    for w in res.warnings:
        warnings.warn(w, stacklevel=2)
    return res


def _exp_interval(ln_v: float, h: float) -> tuple:
    return (math.exp(ln_v - h), math.exp(ln_v + h)) if math.isfinite(h) else (0.0, math.inf)


def _variables(given: dict) -> dict:
    """``delta_hat``, ``Phi``, ``H_eff`` and their standard uncertainties (first order)."""
    def ratio(a, b):
        va, vb = given[a], given[b]
        v = va.value / vb.value
        return v, v * math.hypot(va.err / va.value, vb.err / vb.value)

    dh = ((given["delta_hat"].value, given["delta_hat"].err) if "delta_hat" in given
          else ratio("delta_wet_um", "r_wet_um"))
    he = ((given["H_eff"].value, given["H_eff"].err) if "H_eff" in given
          else ratio("height", "friction"))
    return {"delta_hat": dh, "Phi": (given["phi"].value, given["phi"].err), "H_eff": he}


def _range_warnings(variables: dict, ranges) -> list[str]:
    if not ranges:
        return ["the fit does not record its range (written before 2026-12-15): "
                "extrapolation cannot be checked"]
    out = []
    for var, (v, _) in variables.items():
        lo, hi = ranges.get(var, (None, None))
        if lo is None or hi is None:
            continue
        tol = 1e-9 * max(abs(lo), abs(hi))
        if not lo - tol <= v <= hi + tol:
            out.append(f"{var} = {v:.4g} is outside the fitted range [{lo:.4g}, {hi:.4g}]: "
                       "an extrapolation of the law")
    return out


__all__ = ["predict", "Prediction", "load_fit", "parse_uncertain", "Uncertain"]
