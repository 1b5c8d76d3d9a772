"""Benchmark 4b: peak memory and time of a million-bead run of issue 12's case.

Runs the issue's case (ordered disks, ``Phi`` 2, ``delta_hat`` 0.1, ``f_fr`` 0.01) to the
end or for a set wall time, and reports the process's peak resident set (``VmHWM``,
sampled with the increments' progress): absolute, and over the interpreter warmed up by a
tiny run (imports, numba's cached code), per bead. The issue's targets are 1.5 kB per bead
and 45 min at 10^6. Each increment's wall time is listed: the first 16 increments cost
about a second each; the one where the packing first slides as a whole (17) a quarter of
an hour; the rest 10-60 s (2026-12-24: 43 and 50 min in all on 2 threads). Writes
``benchmarks/results/dem_memory_big.md``.

    python benchmarks/bench_dem_memory_big.py [--beads 1000000] [--seconds 3600] [--threads 2]
    python benchmarks/bench_dem_memory_big.py --param rebuild_momentum=keep --summary

``--summary`` also computes the result's summary (its crack network) and reports its
time and the peak with it. ``--param FIELD=VALUE`` changes a ``dem.Params`` field;
the report is then ``dem_memory_big_FIELD-VALUE.md``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import param_overrides, table, write  # noqa: E402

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
# beads=: the packing bench_dem_scale.py runs at the same M
r = dem.simulate(dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, beads={beads},
                            **{options!r}), observer=observer, threads={threads})
end = dict(t=time.time() - t0, finished=True, hwm=hwm(), base=base,
           max_residual=r.stats["max_residual"], unconverged=r.stats["unconverged"],
           events=len(r.events), iterations=r.iterations)
if {summary!r}:
    t1 = time.time()
    s = r.summary()
    end.update(summary_s=time.time() - t1, hwm_summary=hwm(), N_crack=s["N_crack"])
print(json.dumps(end), flush=True)
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--beads", type=int, default=1_000_000)
    ap.add_argument("--seconds", type=float, default=3600.0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--log", help="also write each increment's line here as it comes "
                    "(to follow a long run)")
    ap.add_argument("--summary", action="store_true",
                    help="compute the result's summary (crack network) after the run")
    ap.add_argument("--param", action="append", default=[], metavar="FIELD=VALUE",
                    help="set a dem.Params field (e.g. rebuild_momentum=keep); repeatable")
    args = ap.parse_args(argv)
    options = param_overrides(args.param)
    root = str(Path(__file__).resolve().parents[1])
    child = _CHILD.format(root=root, beads=args.beads, seconds=args.seconds,
                          threads=args.threads, options=options, summary=args.summary)
    proc = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    out = []
    log = open(args.log, "w", encoding="utf-8") if args.log else None
    for line in proc.stdout:
        out.append(line)
        if log:
            log.write(line)
            log.flush()
    stderr = proc.stderr.read()
    proc.wait()
    if log:
        log.close()
    lines = [json.loads(x) for x in out if x.startswith("{")]
    steps = [d for d in lines if "step" in d]
    end = lines[-1]
    if not steps:
        print(f"error: the run gave no increment ({stderr.strip()[-300:]})", file=sys.stderr)
        return 2
    m = steps[0]["M"]
    rows = [(d["step"], f"{d['t']:.1f}", f"{d['dt']:.1f}", f"{d['hwm'] / 2 ** 20:.0f}")
            for d in steps]
    growth = (end["hwm"] - end["base"]) / m
    opts = ", ".join(f"`{k}={v}`" for k, v in sorted(options.items())) or "default options"
    summary = ""
    if "summary_s" in end:
        summary = (f"- The result's summary (its crack network, `Result.summary()`) took "
                   f"{end['summary_s']:.0f} s; the peak with it: "
                   f"{end['hwm_summary'] / 2 ** 30:.2f} GiB, {end['hwm_summary'] / m:.0f} "
                   f"bytes per bead in all.")
    if end.get("finished"):
        summary += (f"\n- Every relaxation's max residual {end['max_residual']:.3g}, "
                    f"{end['unconverged']} unconverged; {end['events']} events, "
                    f"{end['iterations']} iterations.")
    body = "\n".join([
        f"Options: {opts}.", "",
        (f"Issue 12's case at M = {m} beads, {args.threads} threads: the whole run "
         f"(packing, {len(steps) - 1} increments and their events, the result) in "
         f"{end['t']:.0f} s ({end['t'] / 60:.1f} min)"
         + ("." if "summary_s" in end else "; the crack summary is not computed here.")
         if end.get("finished") else
         f"Issue 12's case at M = {m} beads, {args.threads} threads, stopped after "
         f"{end['t']:.0f} s ({len(steps) - 1} increments done)."), "",
        f"- Peak resident set: {end['hwm'] / 2 ** 30:.2f} GiB, {end['hwm'] / m:.0f} bytes per "
        f"bead in all; {growth:.0f} bytes per bead over the warmed interpreter "
        f"({end['base'] / 2 ** 20:.0f} MiB). Target: 1500 bytes per bead.", summary, "",
        table(("increment (0: the wet packing)", "t [s]", "increment wall [s]",
               "peak RSS [MiB]"), rows),
        "", "" if end.get("finished") else
        "The increment still running when the time ran out is not listed.",
    ])
    name = "dem_memory_big" + "".join(f"_{k}-{v}" for k, v in sorted(options.items()))
    write(name, "DEM benchmark 4b: a million beads' memory and time" if
          end.get("finished") else "DEM benchmark 4b: a million beads' memory, first minutes",
          body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
