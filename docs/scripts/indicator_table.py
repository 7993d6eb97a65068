"""Healthy against cracked: every indicator (docs/indicators.md).  python docs/scripts/indicator_table.py

fan2016, 50 % torque, 2 s, sensor at 0 deg with 20 dB of noise (seed 1), carrier tach.
"""

import warnings

import epicycle
from epicycle.signals.files import Signal
from epicycle.signals.indicators import indicator_table

warnings.simplefilter("ignore")
fan = epicycle.load_preset("fan2016")
cases = {"healthy": {}, "imposed shift, 60 mm, post 1": {"crack.length_mm": 60.0},
         "compliant post, 60 mm, post 1": {"crack.length_mm": 60.0, "crack.model": "compliant-post"}}
tables = {}
for name, ch in cases.items():
    cfg = fan.replace(ch)
    sim = epicycle.simulate(cfg)
    s = sim.sensor(epicycle.Sensor(noise_snr_db=20.0, seed=1))
    sig = Signal(s.total.values, s.attrs["fs_hz"], float(s.time[0]), s.attrs["tach_times_s"])
    tables[name] = indicator_table(sig, 38, 47, 132, 5, records=2)
names = list(cases)
print("| indicator | " + " | ".join(names) + " | ratio imposed/healthy | ratio compliant/healthy |")
print("|---" * (len(names) + 3) + "|")
for k in tables["healthy"]:
    h = tables["healthy"][k]
    vals = [tables[n][k] for n in names]
    r = [v / h if h else float("nan") for v in vals[1:]]
    print(f"| {k} | " + " | ".join(f"{v:.4g}" for v in vals) + " | " + " | ".join(f"{x:.3g}" for x in r) + " |")
