"""Regenerate the figures and numbers of docs/results.md:  python docs/scripts/make_figures.py

Writes docs/figures/*.png and prints the numbers quoted in the document (about a minute on 2 cores).
"""

import json
import warnings
from pathlib import Path

import numpy as np

import epicycle
from epicycle.diagnosis.features import feature_curves, feature_options
from epicycle.plotting import plot_sensor
from epicycle.signals.spectrum import Spectrum, amplitude_spectrum, characteristic_lines, order_amplitudes

OUT = Path(__file__).resolve().parents[1] / "figures"
warnings.simplefilter("ignore", epicycle.EpicycleWarning)


def main():
    OUT.mkdir(exist_ok=True)
    fan = epicycle.load_preset("fan2016")
    # Fig. 11 / 12 analogues: 50 % torque, moderate crack (60 mm) on post 1
    cfg = fan.replace({"crack.length_mm": 60.0})
    sim = epicycle.simulate(cfg, feature_options(cfg, revolutions=10))
    sig = sim.sensor()
    plot_sensor(sig).savefig(OUT / "fig11_sensor_time.png", dpi=100)
    fr = sim.frequencies
    f, A = amplitude_spectrum(sig.total.values, sig.attrs["fs_hz"])
    Spectrum(f, A, lines=characteristic_lines(fr, 2.2 * fr.f_m), meta={"title": "60 mm crack, 50 % torque"}).plot(
        f_max=2.2 * fr.f_m).savefig(OUT / "fig12_sensor_spectrum.png", dpi=100)
    for l in (0.0, 60.0):
        c = fan.replace({"crack.length_mm": l})
        s = epicycle.simulate(c, feature_options(c, revolutions=10)).sensor()
        a, K = order_amplitudes(s.total.values, s.attrs["fs_hz"], fr.f_c, [1, 2, 3, 4, 5], t0=float(s.time[0]))
        print(f"crack {l:g} mm: carrier orders 1-5 of the summed channel [N]:", np.round(a, 1).tolist())
    fc = feature_curves(fan, progress=False)
    for fig, name in zip(fc.plot(), ("fig13_amplitudes.png", "fig14_feature_curves.png", "fig15_total.png")):
        fig.savefig(OUT / name, dpi=100)
    ds = fc.dataset
    print(json.dumps(fc.fits["against_length"], indent=1))
    for v in ("A_sun", "A_ring", "A_channel", "A_sun_planet", "A_ring_planet", "A_fc"):
        print(v, "at 50 %:", np.round(ds[v].sel(torque_percent=50.0).values, 1).tolist())
    print("A_total against torque at 0 and 145 mm:", fc.fits["against_torque"]["0"], fc.fits["against_torque"]["145"])


if __name__ == "__main__":
    main()
