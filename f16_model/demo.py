"""Demo: trim the F-16, fly an elevator 3-2-1-1 and print/plot the response.

Run ``python -m f16_model.demo --help``.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from .errors import F16Error
from .manoeuvres import three_two_one_one
from .simulate import COMMAND_NAMES, simulate
from .state import ControlIndex
from .trim import trim
from .units import RAD2DEG

__all__ = ["main", "run_demo"]


def run_demo(vt_fps=500.0, alt_ft=10000.0, amplitude_deg=1.0, pulse_width_s=0.5,
             duration_s=15.0, fidelity="hifi"):
    """Trim at (vt_fps, alt_ft), fly a 3-2-1-1 starting at 5 s; return (trim, SimResult)."""
    tr = trim(vt_fps, alt_ft, fidelity=fidelity)
    dt = 0.01
    t = np.arange(int(round(duration_s / dt)) + 1) * dt
    cmd = np.repeat(tr.controls.to_array()[None, :len(COMMAND_NAMES)], t.size, axis=0)
    cmd[:, ControlIndex.elevator_deg] += three_two_one_one(t, amplitude_deg, pulse_width_s,
                                                           start_s=5.0)
    sim = simulate(tr.state.to_array()[None], cmd[None], dt_s=dt, fidelity=fidelity)
    return tr, sim


def main(argv=None):
    ap = argparse.ArgumentParser(
        prog="python -m f16_model.demo",
        description="Trim the nonlinear F-16 in level flight, fly an elevator 3-2-1-1 "
                    "after a 5 s trim hold, print the response and save a plot.")
    ap.add_argument("--vt-fps", type=float, default=500.0, help="true airspeed, ft/s (500)")
    ap.add_argument("--alt-ft", type=float, default=10000.0, help="altitude, ft (10000)")
    ap.add_argument("--amplitude-deg", type=float, default=1.0,
                    help="3-2-1-1 elevator amplitude, deg (1)")
    ap.add_argument("--pulse-width-s", type=float, default=0.5, help="unit pulse width, s (0.5)")
    ap.add_argument("--duration-s", type=float, default=15.0, help="flight length, s (15)")
    ap.add_argument("--fidelity", choices=("hifi", "lofi"), default="hifi",
                    help="aerodynamic tables: hifi = NASA TP-1538, lofi = Stevens & "
                         "Lewis (hifi)")
    ap.add_argument("--plot", default="demo_output/demo_3211.png",
                    help="where to save the plot, '' for none (demo_output/demo_3211.png)")
    args = ap.parse_args(argv)
    try:
        tr, sim = run_demo(args.vt_fps, args.alt_ft, args.amplitude_deg, args.pulse_width_s,
                           args.duration_s, args.fidelity)
    except F16Error as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    st, co = tr.state, tr.controls
    print(f"Trim ({args.fidelity}, V = {args.vt_fps:g} ft/s, h = {args.alt_ft:g} ft, "
          f"Mach {float(tr.mach):.3f}):")
    print(f"  alpha {float(st.alpha_rad) * RAD2DEG:9.5f} deg   thrust {float(co.thrust_lbf):9.2f} lbf"
          f"   elevator {float(co.elevator_deg):9.5f} deg")
    print(f"  aileron {float(co.aileron_deg):8.5f} deg   rudder {float(co.rudder_deg):8.5f} deg"
          f"   bank {float(st.phi_rad) * RAD2DEG:8.5f} deg   lef {float(co.lef_deg):7.4f} deg")
    print(f"  largest force/moment derivative: {float(tr.max_residual):.2e}")
    elev = sim.control("elevator_deg")[0]
    alpha_deg = sim.state("alpha_rad")[0] * RAD2DEG
    q_dps = sim.state("q_rps")[0] * RAD2DEG
    vt = sim.state("vt_fps")[0]
    print("\n   t [s]  elev [deg]  alpha [deg]  q [deg/s]    Nz [g]   V [ft/s]")
    for k in range(0, sim.t_s.size, 50):
        print(f"  {sim.t_s[k]:6.2f}  {elev[k]:10.4f}  {alpha_deg[k]:11.4f}"
              f"  {q_dps[k]:9.4f}  {sim.outputs['nz_g'][0, k]:8.4f}"
              f"  {vt[k]:9.3f}")
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
        t = sim.t_s
        axes[0].plot(t, sim.control("elevator_deg", commanded=True)[0], "--",
                     label="commanded")
        axes[0].plot(t, elev, label="actual")
        axes[0].set_ylabel("elevator [deg]")
        axes[0].legend()
        axes[1].plot(t, alpha_deg)
        axes[1].set_ylabel("alpha [deg]")
        axes[2].plot(t, q_dps)
        axes[2].set_ylabel("q [deg/s]")
        axes[3].plot(t, sim.outputs["nz_g"][0])
        axes[3].set_ylabel("Nz [g]")
        axes[3].set_xlabel("time [s]")
        fig.suptitle(f"F-16 {args.fidelity} 3-2-1-1, V = {args.vt_fps:g} ft/s, h = {args.alt_ft:g} ft")
        fig.tight_layout()
        path = Path(args.plot)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=100)
        print(f"\nplot saved to {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
