"""Benchmark 4b: peak memory of a million-bead run of issue 12's case, over its first minutes.

A full 10^6-bead run takes hours on two cores, so this runs the issue's case (ordered
disks, ``Phi`` 2, ``delta_hat`` 0.1, ``f_fr`` 0.01) for a set wall time and reports the
process's peak resident set (``VmHWM``, sampled with the increments' progress): absolute,
and over the interpreter warmed up by a tiny run (imports, numba's cached code), per bead.
The issue's target is 1.5 kB per bead at 10^6. Each increment's wall time is listed: the
first increments, before the packing slides as a whole, cost seconds; the later ones
minutes. Writes ``benchmarks/results/dem_memory_big.md``.

    python benchmarks/bench_dem_memory_big.py [--beads 1000000] [--seconds 600] [--threads 2]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import table, write  # noqa: E402

# The child prints one JSON line per increment and exits after the time limit.
_CHILD = r"""
import json, os, sys, threading, time
sys.path.insert(0, {root!r})
import dem

def hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM"):
            return int(line.split()[1]) * 1024

dem.simulate(dem.Params(phi=1.2, delta_hat=0.1, friction=0.05, disk_radius=2))
base = hwm()
radius = int(round(dem.lattice_disk_radius_for_beads({beads})))
t0 = time.time()
last = [t0]

def observer(frame):
    now = time.time()
    print(json.dumps(dict(t=now - t0, dt=now - last[0], step=frame["step"],
                          M=len(frame["positions"]), hwm=hwm(), base=base)), flush=True)
    last[0] = now

def stop():
    time.sleep({seconds})
    print(json.dumps(dict(t=time.time() - t0, stopped=True, hwm=hwm(), base=base)), flush=True)
    os._exit(0)

threading.Thread(target=stop, daemon=True).start()
dem.simulate(dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=radius),
             observer=observer, threads={threads})
print(json.dumps(dict(t=time.time() - t0, finished=True, hwm=hwm(), base=base)), flush=True)
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--beads", type=int, default=1_000_000)
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args(argv)
    root = str(Path(__file__).resolve().parents[1])
    child = _CHILD.format(root=root, beads=args.beads, seconds=args.seconds,
                          threads=args.threads)
    proc = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True)
    lines = [json.loads(x) for x in proc.stdout.splitlines() if x.startswith("{")]
    steps = [d for d in lines if "step" in d]
    end = lines[-1]
    if not steps:
        print(f"error: the run gave no increment ({proc.stderr.strip()[-300:]})", file=sys.stderr)
        return 2
    m = steps[0]["M"]
    rows = [(d["step"], f"{d['t']:.1f}", f"{d['dt']:.1f}", f"{d['hwm'] / 2 ** 20:.0f}")
            for d in steps]
    growth = (end["hwm"] - end["base"]) / m
    body = "\n".join([
        f"Issue 12's case at M = {m} beads, {args.threads} threads, stopped after "
        f"{end['t']:.0f} s ({'finished' if end.get('finished') else 'stopped'}; "
        f"{len(steps) - 1} increments done).", "",
        f"- Peak resident set: {end['hwm'] / 2 ** 30:.2f} GiB, {end['hwm'] / m:.0f} bytes per "
        f"bead in all; {growth:.0f} bytes per bead over the warmed interpreter "
        f"({end['base'] / 2 ** 20:.0f} MiB). Target: 1500 bytes per bead.", "",
        table(("increment (0: the wet packing)", "t [s]", "increment wall [s]",
               "peak RSS [MiB]"), rows),
        "", "The increment still running when the time ran out is not listed.",
    ])
    write("dem_memory_big", "DEM benchmark 4b: a million beads' memory, first minutes", body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
