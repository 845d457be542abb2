"""Benchmark: the gate of a two-leg voyage with the memos of one command on and off, side by side.

A type 1 three-axis system on a submarine at 60° N on WGS84 (a Gauss-Markov gyro drift, a gyro bias, a
gyro random walk; fixes ignored by the free-inertial gate), two legs (18 kn on 300°, 8 kn on 170°) and two
window requirements over the whole voyage (horizontal CEP95 and azimuth): hundreds of segments of frozen
coefficients, each propagated by every budget of the command (the budget at the requirement time, the
angle-state check on the 5-s window grid, the window's grid budget and the budget at each peak).

In one process, interleaved, CPU time (``time.process_time``) of ``errbudget.cli.main(["gate", FILE])``
(stdout captured, every memo emptied before each run, as a fresh command starts):

(a) **memos off**: the memo of discrete steps (:data:`errbudget.stochastic.propagation.STEPS`) with no
    room, the three-axis plants and the voyage rows not kept: every step discretised again, as with the
    old 512-entry memo that a voyage's few thousand distinct steps overran (the other savings, the shared
    window budget and a row's kept segment ends, are code paths and stay on);
(b) **memos on**, as shipped.

Both sides must print the same bytes (checked). Prints the median CPU seconds of each and the ratio.

Usage::

    python benchmarks/bench_voyage.py [--legs 2,4] [--repeat 3]    # legs' durations, h
    python benchmarks/bench_voyage.py --legs 8,14 --repeat 1         # the 22-h voyage
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import statistics
import sys
import tempfile
import time

MODEL = """\
name = "sub"
mechanisation = "type1-3axis"
description = "type 1 platform on a submarine, 60 N, WGS84, two legs"
[earth]
radius = "6378137 m"
gravity = "9.81 m/s^2"
latitude = "60 deg"
ellipticity = 0.0033528
[pendulum]
unbalance = "0.2 kg*m"
moment_of_inertia = "1e-2 kg*m^2"
[tuning]
mistuning = 1e-4
lag = "0.01 s"
[gyro]
angular_momentum = "1e5 g*cm^2/s"
float_inertia = "1000 g*cm^2"
[[legs]]
duration = "{leg1} h"
speed = "18 kn"
course = "300 deg"
[[legs]]
duration = "{leg2} h"
speed = "8 kn"
course = "170 deg"
[[sources]]
name = "gyro drift xy"
acts_on = "float_torque_inertial"
axis = "xy"
kind = "gauss_markov"
value = "0.004 deg/h"
correlation_time = "2 h"
[[sources]]
name = "gyro bias z"
acts_on = "float_torque"
axis = "z"
kind = "random_constant"
value = "0.003 deg/h"
[[sources]]
name = "gyro rw z"
acts_on = "float_torque"
axis = "z"
kind = "white"
value = "0.001 deg/sqrt(h)"
[[requirements]]
output = "horizontal"
statistic = "CEP95"
limit = "3 nmi"
over = "0..{end} h"
[[requirements]]
output = "azimuth"
limit = "15 arcmin"
over = "0..{end} h"
"""


def memos(on: bool) -> None:
    """Empty every memo of one command; ``on``: with their shipped bounds, else with none kept."""
    from errbudget.engine import voyage
    from errbudget.plant import threeaxis
    from errbudget.stochastic import propagation

    for memo, bound in ((propagation.STEPS, "max_bytes"), (threeaxis.PLANTS, "max_items"), (voyage.ROWS, "max_bytes")):
        memo.clear()
        memos.saved = getattr(memos, "saved", {})
        memos.saved.setdefault(id(memo), getattr(memo, bound))
        setattr(memo, bound, memos.saved[id(memo)] if on else 0)
    propagation.STABLE.clear()


def gate(path: str) -> tuple[float, str]:
    """CPU seconds of ``errbudget gate PATH`` in-process, and its stdout (exit 0 or 1: a verdict)."""
    from errbudget.cli import main

    sink = io.StringIO()
    t0 = time.process_time()
    with contextlib.redirect_stdout(sink):
        try:
            main(["-q", "gate", path])
            code = 0
        except SystemExit as exc:
            code = exc.code
    elapsed = time.process_time() - t0
    if code not in (0, 1):
        raise SystemExit(f"errbudget gate exited {code}")
    return elapsed, sink.getvalue()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--legs", default="2,4", help="the two legs' durations, h (default 2,4; the example: 8,14)")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each side; the median is reported")
    args = parser.parse_args()
    leg1, leg2 = (float(v) for v in args.legs.split(","))
    text = MODEL.format(leg1=f"{leg1:g}", leg2=f"{leg2:g}", end=f"{leg1 + leg2:g}")
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "sub.toml")
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)
        from errbudget.model.modelfile import load
        from errbudget.plant.voyage import voyage_pieces

        segments = len(voyage_pieces(load(path), 3600.0 * (leg1 + leg2)))
        memos(True)
        gate(path)                                   # imports and unit parsing, outside the timings
        off, on, outputs = [], [], set()
        for _ in range(args.repeat):                 # interleaved: a change of machine load hits both sides
            memos(False)
            elapsed, out = gate(path)
            off.append(elapsed)
            outputs.add(out)
            memos(True)
            elapsed, out = gate(path)
            on.append(elapsed)
            outputs.add(out)
        memos(True)
    if len(outputs) != 1:
        raise SystemExit("the two sides printed different outputs")
    t_off, t_on = statistics.median(off), statistics.median(on)
    print(f"gate of a {leg1:g} h + {leg2:g} h voyage ({segments} segments), 2 window requirements; "
          f"CPU s, median of {args.repeat}")
    print(f"memos off  {t_off:8.2f} s")
    print(f"memos on   {t_on:8.2f} s")
    print(f"ratio on/off {t_on / t_off:6.3f}   (same output: yes)")


if __name__ == "__main__":
    sys.exit(main())
