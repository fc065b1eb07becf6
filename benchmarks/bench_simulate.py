"""Wall time to simulate 128 manoeuvres of 60 s at 100 Hz in one batch (hi-fi, actuators).

Each flight is trimmed over Mach 0.3-0.8 and 10,000-30,000 ft and flies an elevator
3-2-1-1 after a 5 s trim hold. Baseline measured in the same run: one flight alone
(the batch speed-up is 128 x single / batch). Target: under 30 s.

Run: ``python benchmarks/bench_simulate.py``
"""

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from f16_model.manoeuvres import three_two_one_one  # noqa: E402
from f16_model.simulate import simulate  # noqa: E402
from f16_model.trim import trim  # noqa: E402


def main(n_flights=128, duration_s=60.0, fidelity="hifi"):
    mach = np.linspace(0.3, 0.8, n_flights)
    alt = np.tile([10000.0, 20000.0, 30000.0, 15000.0], n_flights // 4 + 1)[:n_flights]
    tr = trim(mach=mach, alt_ft=alt, fidelity=fidelity)
    t = np.arange(int(round(duration_s * 100)) + 1) * 0.01
    cmd = np.repeat(tr.controls.to_array()[:, None, :4], t.size, axis=1)
    cmd[:, :, 1] += three_two_one_one(t, 1.0, 0.5, start_s=5.0)
    t0 = time.perf_counter()
    sim = simulate(tr.state, cmd, fidelity=fidelity)
    tb = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate(tr.state.to_array()[:1], cmd[:1], fidelity=fidelity)
    ts = time.perf_counter() - t0
    samples = n_flights * t.size
    print(f"{fidelity}: {n_flights} flights x {duration_s:g} s at 100 Hz (2 RK4 steps/sample): "
          f"{tb:.1f} s ({samples / tb:.0f} logged samples/s); one flight alone {ts:.2f} s "
          f"-> batch {n_flights * ts / tb:.0f}x faster than flying them one by one; "
          f"target < 30 s: {'met' if tb < 30 else 'missed'}")
    assert np.isfinite(sim.x).all()


if __name__ == "__main__":
    main()
