"""Imported once by the local pool's fork server, so that its workers start warm.

Loading ``dem``'s numba kernels from the on-disk cache takes about half a second per
process. The fork server does it once, with one tiny run, and every worker forked from
it inherits the loaded kernels. Any failure here is ignored: the workers then load the
kernels themselves, and a real problem shows up in the runs, where it is reported.
"""

try:
    import dem

    dem.simulate(dem.Params(phi=1.5, delta_hat=0.1, friction=0.05, disk_radius=1))
except Exception:  # pragma: no cover - see the module docstring
    pass
