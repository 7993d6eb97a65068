"""Benchmark: the periodic route (shooting) against time-marching, and a 2 x 300 speed sweep.

    python benchmarks/bench_periodic.py

1. The N f_c feature of the paper's case (fan2016, 60 mm crack on post 1, 50 % torque) from
   10 carrier revolutions: time-marched (rtol 1e-6, 20 kHz, one revolution of lead), synthesised
   from the periodic orbit (20 kHz), and computed from the orbit's Fourier series (no sampling);
   all against a reference march at rtol 1e-10 sampled at 200 kHz, where aliasing of the mesh
   harmonics into the feature is negligible (at 20 kHz it is 0.1-0.4 %).
2. The Fig. 10 sweep (alshyyab2007, 100-15000 r/min, 300 speeds, up and down, 2 processes).
"""

import time
import warnings

import numpy as np

import epicycle
from epicycle.features import crack_feature, feature_options
from epicycle.frequency_response import sweep_speed
from epicycle.options import Dopri5, SolverOptions
from epicycle.periodic import periodic_crack_feature, simulate_periodic

warnings.simplefilter("ignore", epicycle.EpicycleWarning)


def feature(sim):
    return crack_feature(sim.sensor(), sim.dataset)


def best(f, repeat=3):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main():
    # the case measured in RESULTS.md (period-2): without the post's inertial load (default before epicycle 0.2)
    cfg = epicycle.load_preset("fan2016").replace({"crack.length_mm": 60.0, "crack.post_inertia": False})
    opts = feature_options(cfg, revolutions=10)
    cfg_p = cfg.replace({"solver.duration_s": opts.duration, "solver.lead_time_s": opts.lead_time})
    ref_opts = feature_options(cfg, revolutions=10, fs=200000.0)
    ref = feature(epicycle.simulate(cfg, SolverOptions(Dopri5(rtol=1e-10, atol=1e-15), duration=ref_opts.duration,
                                                       lead_time=ref_opts.lead_time, fs=ref_opts.fs)))
    feature(epicycle.simulate(cfg, opts))
    feature(simulate_periodic(cfg_p, n=2))       # compile
    periodic_crack_feature(cfg, n=2)
    t_march, f_march = best(lambda: feature(epicycle.simulate(cfg, opts)))
    t_per, f_per = best(lambda: feature(simulate_periodic(cfg_p, n=2)))
    t_four, f_four = best(lambda: periodic_crack_feature(cfg, n=2))
    print(f"{'route':42s} {'wall':>10s} {'A_channel(N f_c)':>18s} {'rel. error':>11s} {'A_fc':>12s} {'rel. error':>11s}")
    print(f"{'reference: time-march, rtol 1e-10, 200 kHz':42s} {'':>10s} {ref.A_channel:18.4f} {'':>11s} {ref.A_fc:12.2f}")
    for name, t, f in (("time-march, rtol 1e-6, 20 kHz", t_march, f_march),
                       ("periodic, synthesised at 20 kHz", t_per, f_per),
                       ("periodic, orbit Fourier series", t_four, f_four)):
        print(f"{name:42s} {t * 1e3:8.1f} ms {f.A_channel:18.4f} {abs(f.A_channel / ref.A_channel - 1):11.1e} "
              f"{f.A_fc:12.2f} {abs(f.A_fc / ref.A_fc - 1):11.1e}")
    print(f"speed-up of the periodic route: synthesised {t_march / t_per:.1f} x, Fourier series "
          f"{t_march / t_four:.1f} x   (target >= 10 x at the same feature accuracy)")

    al = epicycle.load_preset("alshyyab2007")
    sweep_speed(al, np.linspace(5000, 5100, 2), workers=1)
    t0 = time.perf_counter()
    sw = sweep_speed(al, np.linspace(100, 15000, 300))
    t_sweep = time.perf_counter() - t0
    print(f"sweep 2 x 300 speeds, 2 processes: {t_sweep:.1f} s   (target <= 20 s); "
          f"{sw.dataset.attrs['n_not_converged']} speeds without an orbit")


if __name__ == "__main__":
    main()
