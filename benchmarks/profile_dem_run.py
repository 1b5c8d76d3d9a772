"""Where one drying run spends its time: increment relaxations against event handling.

Wraps ``dem.drying._Run.relax_increment`` (the relaxation after each radius change)
and ``_Run.break_until_stable`` (every event at one radius: break checks, breaks,
re-relaxations) with timers, for whichever engine ``import dem`` finds (put an
exported older tree first on ``PYTHONPATH`` to profile it). Prints one markdown table.

    python benchmarks/profile_dem_run.py 10969
"""

from __future__ import annotations

import os
import sys
import time

import dem
import dem.drying as D


def profile(beads):
    acc = {"increment relaxations": [0.0, 0, 0, 0], "events (break_until_stable)": [0.0, 0, 0, 0]}

    def wrap(name, fn):
        def inner(self, *a, **k):
            t0, it0, w0, r0 = time.process_time(), self.iterations, self.work, self.relaxations
            out = fn(self, *a, **k)
            row = acc[name]
            row[0] += time.process_time() - t0
            row[1] += self.iterations - it0
            row[2] += self.work - w0
            row[3] += self.relaxations - r0
            return out
        return inner

    D._Run.relax_increment = wrap("increment relaxations", D._Run.relax_increment)
    D._Run.break_until_stable = wrap("events (break_until_stable)", D._Run.break_until_stable)
    dem.simulate(dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=2))
    for row in acc.values():
        row[:] = [0.0, 0, 0, 0]
    load = os.getloadavg()[0]
    t0 = time.process_time()
    r = dem.simulate(dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, beads=beads))
    total = time.process_time() - t0
    lines = [f"M={r.M}, engine {os.path.dirname(dem.__file__)}, load average {load:.1f}, "
             f"CPU {total:.1f} s in all, {len(r.events)} events", "",
             "| phase | CPU [s] | share | relaxations | iterations | bead updates | "
             "bead updates / relaxation |", "|---|---|---|---|---|---|---|"]
    for name, (cpu, its, work, rel) in acc.items():
        lines.append(f"| {name} | {cpu:.2f} | {cpu / total:.0%} | {rel} | {its} | {work} | "
                     f"{work / max(rel, 1):.0f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(profile(int(sys.argv[1]) if len(sys.argv) > 1 else 3259))
