"""Run parameters: the dimensionless groups of model.md section 1 plus solver options.

Every option model.md marks as a **choice** is a named field here with its default.
Reduced units: length ``R_wet``, force ``2*pi*gamma*R_wet`` (model.md section 1).
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, fields

__all__ = ["Params", "params_from_dimensional", "CHOICES", "STIFFENING_EXPONENT",
           "field_help"]

#: The paper's stiffening exponent ``m`` (``K ~ R**(-3m)``, Hertzian beads): the default.
STIFFENING_EXPONENT = 9.0 / 4.0

_SCHEDULES = ("volume", "radius")
_EVENT_MODES = ("one", "batch", "bisection")
_CRITERIA = ("contact_loss", "max_tension")
_SOLVERS = ("fista", "proximal", "fire")
_PREDICTORS = ("none", "secant")
_FRICTION_SCALINGS = ("constant", "radius")
_PREPARATIONS = ("jammed", "pendular")
_REBUILD_MOMENTA = ("restart", "keep")

#: The allowed values of each choice field of :class:`Params` (the command line offers
#: them as its choices).
CHOICES = {"schedule": _SCHEDULES, "events": _EVENT_MODES, "criterion": _CRITERIA,
           "solver": _SOLVERS, "predictor": _PREDICTORS,
           "friction_scaling": _FRICTION_SCALINGS, "preparation": _PREPARATIONS,
           "rebuild_momentum": _REBUILD_MOMENTA}


def _finite(name, value, *, low=None, high=None, low_open=False, high_open=False):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if low is not None and (value < low or (low_open and value == low)):
        bound = f"> {low}" if low_open else f">= {low}"
        raise ValueError(f"{name} must be {bound}, got {value!r}")
    if high is not None and (value > high or (high_open and value == high)):
        bound = f"< {high}" if high_open else f"<= {high}"
        raise ValueError(f"{name} must be {bound}, got {value!r}")
    return value


def _integer(name, value, *, low):
    if isinstance(value, bool) or not float(value).is_integer():
        raise ValueError(f"{name} must be an integer, got {value!r}")
    value = int(value)
    if value < low:
        raise ValueError(f"{name} must be >= {low}, got {value}")
    return value


def _choice(name, value, options):
    if value not in options:
        raise ValueError(f"{name} must be one of {', '.join(options)}; got {value!r}")
    return value


@dataclass(frozen=True)
class Params:
    """Parameters of one drying run, in reduced units (validated, immutable).

    Parameters
    ----------
    phi : float
        Shrinkability ``Phi = R_wet**3 / R_dry**3`` [-], >= 1.
    delta_hat : float
        Wet compression ``delta_wet / R_wet`` [-], in (0, 1).
    friction : float
        Static substrate friction threshold ``f_fr = F_fr / (2*pi*gamma*R_wet)``
        [force], >= 0. Per bead (model.md section 4).
    m : float
        Stiffening exponent, ``K = K_wet * (R_wet/R)**(3m)``; default 9/4.
    disk_radius : float, optional
        Packing radius [lattice spacings]. Give exactly one of ``disk_radius``, ``beads``.
    beads : int, optional
        Bead count. Ordered packings use the lattice disk with the nearest count;
        disordered packings have exactly this many beads.
    disordered : bool
        Disordered polydisperse packing (``dem._disordered``) instead of the lattice.
    seed : int
        Seed of ``numpy.random.default_rng`` for the packing's disorder. Disordered
        packings always use it; ordered ones only when ``lattice_polydispersity`` or
        ``site_jitter`` is non-zero (the perfect lattice has no randomness).
    polydispersity : float
        Disordered packings: wet radii uniform in ``[1-p, 1+p]`` (then scaled to mean 1),
        at most 0.5. Every bead shrinks by the same ratio ``rho`` and all share one
        modulus ``K(rho) = K_wet * rho**(-3m)``, so ``delta_eq`` is common to all pairs;
        pair forces use ``R_eff = R_i R_j/(R_i + R_j)`` (model.md sections 2-3).
        Ignored for ordered packings (see ``lattice_polydispersity``).
    lattice_polydispersity : float
        Ordered packings: wet radii uniform in ``[1-p, 1+p]``, rescaled to mean 1, in
        [0, 0.5] (default 0, the perfect lattice). The beads sit on the lattice sites
        (spacing ``2 - delta_hat``), bonded to their lattice neighbours, and are relaxed
        without friction to the wet equilibrium; bonds whose beads no longer touch are
        dropped (``dem._lattice_disorder``). Measured at ``delta_hat`` 0.1, 3259
        beads: coordination 5.87 (every lattice bond kept) up to p = 0.02, 5.63 at
        0.05, 5.12 at 0.1; bonded overlaps ``delta_hat`` ± 12% (p = 0.02) to ± 20%
        (p = 0.1). Ignored for disordered packings.
    site_jitter : float
        Ordered packings: each lattice site displaced uniformly in a disk of this radius
        [R_wet] before the wet equilibration, in [0, 0.5] (default 0). With equal radii
        the relaxation undoes it (the perfect lattice is the bonded equilibrium): only
        the bonds it opened (``delta <= 0``) are lost, and the beads return to the
        lattice within ~1e-5. Ignored for disordered packings.
    preparation : {"jammed", "pendular"}
        Disordered packings: bonds join the beads touching at jamming (default), or,
        "pendular", every pair in contact after the capillary compression, bonded and
        re-relaxed in rounds until no new contact appears (``dem._disordered``). In
        this model a liquid bridge needs contact (a bond breaks at ``delta <= 0``).
        Measured coordination (polydispersity 0.1, ``delta_hat`` 0.1): jammed 3.8-4.1
        at 300 beads, 4.14 at 3259; pendular 4.1-4.2 and 4.39; bonded overlaps
        ``delta_hat`` ± 6-14% for both. Ignored for ordered packings.
    schedule : {"volume", "radius"}
        Drying schedule (**choice**): ``rho**3`` linear in the step count (constant
        evaporation rate; default) or ``rho`` linear.
    n_steps : int
        Base number of schedule increments from wet to dry (default 100).
    max_overlap_step : float
        Adaptive drying (model.md section 8): one increment may shrink the overlap of a
        bond held in place by at most this fraction of the current ``delta_eq(rho)``,
        i.e. ``d_rho <= max_overlap_step * delta_eq(rho) / 2`` (default 0.1). Doubling
        the resolution means doubling ``n_steps`` and halving this.
    events : {"one", "batch", "bisection"}
        Event detection (model.md section 5): break only the most overstretched bond and
        re-relax (default); break all overstretched bonds at once; or locate the first
        break inside an increment by bisection in ``rho`` first, then proceed as "one".
    criterion : {"contact_loss", "max_tension"}
        Bond breaks when ``delta <= 0`` (default) or when ``delta < delta_eq/3``.
    tie_tolerance : float
        Bonds whose stretch ``1 - delta/delta_eq`` is within this of the largest are
        tied; ties go to the smallest bond index (default 1e-9).
    bisection_tolerance : float
        ``bisection`` mode stops when the bracket in ``rho`` is below this fraction of
        ``delta_eq`` (default 1e-3).
    solver : {"fista", "proximal", "fire"}
        Accelerated proximal gradient with adaptive restart (default), plain proximal
        gradient (the reference: no momentum, the overdamped path of beads sliding
        against friction; 5-10x slower), or ``"fire"``: the drying increments relaxed
        with FIRE 2.0's inertial adaptation over the same proximal displacement
        (``dem._fire``), the events with FISTA as the default (0.7x the default's CPU
        time at 10^5-10^6 beads, the same ensemble statistics). All three meet the
        same certificate. On random packings of 10^4 beads fista and proximal break the
        same bonds within 0.5 %; on a perfect lattice of 36,295 beads the proximal
        gradient breaks 11 % fewer (``benchmarks/results/solver_path.md``). For
        ``"fire"`` against the default see ``benchmarks/results/dem_scale_notes.md``
        (session 21).
    tol : float
        Convergence: max over beads of the proximal gradient-mapping norm [force]
        (default 1e-8).
    predictor : {"none", "secant"}
        Start of each drying increment's relaxation: the anchor itself (default), or
        the anchor plus the previous increment's displacement scaled to the new step
        (only the start changes, not the problem; but the problem is non-convex and
        the predictor may land in a minimum that descent from the anchor would not
        reach, so events differ; the default is the physical path).
    max_iter : int
        Iteration cap per relaxation (default 200000); a capped relaxation is reported,
        never looped on.
    rebond : bool
        Whether broken bonds re-form on renewed contact (default False, model.md 3).
    friction_scaling : {"constant", "radius"}
        ``F_fr`` constant while drying (default, as the paper) or proportional to ``rho``.
    rebuild_momentum : {"restart", "keep"}
        What a neighbour-list rebuild does to the solver's momentum: restart it from
        rest (default; what every earlier version did) or keep it. Both meet the same
        tolerance, but they take different paths through this non-convex problem.
        Random packings and lattices with 5 % radius scatter break the same bonds
        either way (ensembles up to 10^4 beads within their errors; within 0.15 % up
        to 10^5 beads). A perfect lattice does not: there the solver's momentum sets
        the crack count. Keeping it breaks 4.5 % more bonds at 36,295 beads and 10 %
        more at 10^5, as does the default with a wider neighbour-list skin (fewer
        restarts), and the plain proximal gradient (no momentum) 11 % fewer than the
        default (``benchmarks/results/solver_path.md``). Keeping it saves little at
        10^5 beads (92 s against 95 s on 2 threads, quiet machine) and a third at 10^6
        (34 against 51 min). An option for exploring, not a replacement. (Figures of
        session 18's engine; session 20's tighter step bound moved the perfect
        lattice's counts again.)
    """

    phi: float
    delta_hat: float
    friction: float
    m: float = STIFFENING_EXPONENT
    disk_radius: float | None = None
    beads: int | None = None
    disordered: bool = False
    seed: int = 0
    polydispersity: float = 0.1
    schedule: str = "volume"
    n_steps: int = 100
    max_overlap_step: float = 0.1
    events: str = "one"
    criterion: str = "contact_loss"
    tie_tolerance: float = 1e-9
    bisection_tolerance: float = 1e-3
    solver: str = "fista"
    tol: float = 1e-8
    predictor: str = "none"
    max_iter: int = 200_000
    rebond: bool = False
    friction_scaling: str = "constant"
    # packing disorder (documented beside polydispersity; appended so that positional
    # construction keeps working)
    lattice_polydispersity: float = 0.0
    site_jitter: float = 0.0
    preparation: str = "jammed"
    rebuild_momentum: str = "restart"

    def __post_init__(self):
        s = object.__setattr__
        s(self, "phi", _finite("phi", self.phi, low=1.0))
        s(self, "delta_hat", _finite("delta_hat", self.delta_hat, low=0.0, high=1.0,
                                     low_open=True, high_open=True))
        s(self, "friction", _finite("friction", self.friction, low=0.0))
        s(self, "m", _finite("m", self.m, low=0.0))
        if (self.disk_radius is None) == (self.beads is None):
            raise ValueError("give exactly one of disk_radius and beads")
        if self.disk_radius is not None:
            s(self, "disk_radius", _finite("disk_radius", self.disk_radius, low=0.0))
        else:
            s(self, "beads", _integer("beads", self.beads, low=1))
        if not isinstance(self.disordered, bool):
            raise ValueError(f"disordered must be True or False, got {self.disordered!r}")
        s(self, "seed", _integer("seed", self.seed, low=0))
        s(self, "polydispersity", _finite("polydispersity", self.polydispersity, low=0.0,
                                          high=0.5))
        s(self, "lattice_polydispersity", _finite("lattice_polydispersity",
                                                  self.lattice_polydispersity, low=0.0,
                                                  high=0.5))
        s(self, "site_jitter", _finite("site_jitter", self.site_jitter, low=0.0, high=0.5))
        _choice("preparation", self.preparation, _PREPARATIONS)
        _choice("schedule", self.schedule, _SCHEDULES)
        s(self, "n_steps", _integer("n_steps", self.n_steps, low=1))
        s(self, "max_overlap_step", _finite("max_overlap_step", self.max_overlap_step,
                                            low=0.0, low_open=True))
        _choice("events", self.events, _EVENT_MODES)
        _choice("criterion", self.criterion, _CRITERIA)
        s(self, "tie_tolerance", _finite("tie_tolerance", self.tie_tolerance, low=0.0))
        s(self, "bisection_tolerance", _finite("bisection_tolerance",
                                               self.bisection_tolerance, low=0.0,
                                               low_open=True))
        _choice("solver", self.solver, _SOLVERS)
        _choice("predictor", self.predictor, _PREDICTORS)
        _choice("rebuild_momentum", self.rebuild_momentum, _REBUILD_MOMENTA)
        s(self, "tol", _finite("tol", self.tol, low=0.0, low_open=True))
        s(self, "max_iter", _integer("max_iter", self.max_iter, low=1))
        if not isinstance(self.rebond, bool):
            raise ValueError(f"rebond must be True or False, got {self.rebond!r}")
        if self.rebond:
            raise ValueError("rebond=True is not implemented yet; broken bonds do not re-form")
        _choice("friction_scaling", self.friction_scaling, _FRICTION_SCALINGS)

    # -- derived -----------------------------------------------------------------
    @property
    def H_eff(self) -> float:
        """Effective height ``1/f_fr`` of a monolayer (paper eq. 3); inf at zero friction."""
        return math.inf if self.friction == 0 else 1.0 / self.friction

    @property
    def rho_dry(self) -> float:
        """Dry radius ratio ``Phi**(-1/3)``."""
        return self.phi ** (-1.0 / 3.0)

    def delta_eq(self, rho):
        """Equilibrium compression ``delta_hat * rho**(3m)`` [R_wet] at radius ratio rho."""
        return self.delta_hat * rho ** (3.0 * self.m)

    def friction_at(self, rho) -> float:
        """Friction threshold [force] at radius ratio rho (``friction_scaling``)."""
        return self.friction * (rho if self.friction_scaling == "radius" else 1.0)

    # -- (de)serialisation --------------------------------------------------------
    def to_dict(self) -> dict:
        """Plain-JSON dict of all fields."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, d: dict) -> "Params":
        """Inverse of :meth:`to_dict`; unknown keys raise ``ValueError``."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown Params field(s): {', '.join(unknown)}")
        return cls(**d)

    def replace(self, **changes) -> "Params":
        """Copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


def field_help() -> dict[str, str]:
    """``field -> first sentence of its description`` in the :class:`Params` docstring,
    as plain text (markup removed): the command line's help, written once."""
    doc = Params.__doc__.split("----------\n", 1)[1]
    out, name = {}, None
    for line in doc.splitlines():
        head = re.match(r"^    (\w+) : ", line)
        if head:
            name = head.group(1)
            out[name] = ""
        elif name and line.startswith("        "):
            out[name] += " " + line.strip()
    plain = {k: re.sub(r"\*\*(\w+)\*\*", r"\1", v.replace("``", "")).strip()
             for k, v in out.items()}
    # a sentence ends at a full stop followed by a capital (not at "i.e. d_rho")
    return {k: re.split(r"(?<=\.)\s+(?=[A-Z])", v, maxsplit=1)[0] for k, v in plain.items()}


def params_from_dimensional(*, gamma, K_wet, R_wet, R_dry, F_fr, m=STIFFENING_EXPONENT,
                            **options):
    """Build :class:`Params` from dimensional inputs (any consistent unit system).

    Parameters
    ----------
    gamma : float
        Surface tension [force / length].
    K_wet : float
        Wet bead modulus [force / length**2].
    R_wet, R_dry : float
        Wet and dry bead radii [length].
    F_fr : float
        Substrate friction threshold per bead [force].
    m : float
        Stiffening exponent.
    **options
        Remaining :class:`Params` fields (packing size, solver options).

    Notes
    -----
    ``Phi = (R_wet/R_dry)**3``, ``delta_hat = 8*pi*gamma/(3*K_wet*R_wet)`` (paper eq. 2),
    ``f_fr = F_fr/(2*pi*gamma*R_wet)`` (model.md section 1).
    """
    phi = (R_wet / R_dry) ** 3
    delta_hat = 8.0 * math.pi * gamma / (3.0 * K_wet * R_wet)
    friction = F_fr / (2.0 * math.pi * gamma * R_wet)
    return Params(phi=phi, delta_hat=delta_hat, friction=friction, m=m, **options)
