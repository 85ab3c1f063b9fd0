"""test_python.py: python/flexid.py over the shared library: frequencies at many
configurations against the model's validated table and against the flexid program bit for bit,
errors as exceptions with the library's message, and a fit of the Table 3 peaks from Python
that reaches the program's result. Prints "N passed, N failed"."""
import csv
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
import flexid  # noqa: E402

passed = failed = 0


def check(ok, what):
    global passed, failed
    if ok:
        passed += 1
        print("ok:", what)
    else:
        failed += 1
        print("FAILED:", what)


flexid_bin = os.environ.get("FLEXID", "build/flexid")
arm = flexid.Arm()
check(flexid.version().count(".") == 2, f"version {flexid.version()}")
check(abs(arm["m"] - 0.3846) < 1e-15 and arm.njoints == 3, "the reference arm's parameters")

# the validated table (docs/model.md, "Frequencies and families"): flexible modes at th1 = 0
table = {(90, 0): [3.9772, 8.2485, 13.7494, 16.6444], (60, 60): [2.7903, 8.2526, 12.7282, 13.2890],
         (45, 90): [2.3564, 8.2651, 11.7701, 12.5723], (30, 120): [2.1409, 8.2972, 10.0404, 12.5194],
         (15, 150): [2.0242, 7.1420, 8.3851, 12.5271]}
f, fam = arm.frequencies([[0, a, b] for (a, b) in table])
ok = f.shape == (5, 7) and all(np.all(row[:3] == 0) for row in f)
for row, want in zip(f, table.values()):
    ok = ok and np.allclose(row[3:], want, atol=6e-5)
check(ok, "the validated frequencies, three rigid modes per configuration")
check(list(fam[1]) == ["t", "r", "r", "t", "r", "r", "t"], f"families at (60, 60): {''.join(fam[1])}")

# 500 random configurations, locked and in Hz: the same digits as the program's CSV
rng = np.random.default_rng(5)
configs = np.column_stack([rng.uniform(-180, 180, 500), rng.uniform(0, 180, 500), rng.uniform(-180, 180, 500)])
configs = np.round(configs, 4)
f, fam = arm.frequencies(configs, locks=(2, 3), unit="Hz")
with tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False) as tmp:
    tmp.write("config,theta1_deg,theta2_deg,theta3_deg\n")
    for i, c in enumerate(configs):
        tmp.write(f"c{i},{c[0]:.4f},{c[1]:.4f},{c[2]:.4f}\n")
out = subprocess.run([flexid_bin, "freq", "--configs", tmp.name, "--lock", "2,3", "--unit", "hz", "--format", "csv"],
                     capture_output=True, text=True, check=True).stdout
os.unlink(tmp.name)
rows = list(csv.DictReader(out.splitlines()))
same = len(rows) == int(np.sum(~np.isnan(f)))
for r in rows:
    i, m = int(r["config"][1:]), int(r["mode"]) - 1
    same = same and float(r["freq"]) == float(f"{f[i, m]:.10g}") and r["family"] == fam[i, m]
check(same, f"500 locked configurations in Hz: the program's {len(rows)} rows, digit for digit")

try:
    arm["k"] = -1
    check(False, "a negative stiffness raises")
except flexid.Error as e:
    check("must be" in str(e) and arm["k"] == 1.0, f"a negative stiffness raises, the arm unchanged: {e}")
try:
    arm.frequencies([[0, 60]])
    check(False, "two angles for three joints raise")
except flexid.Error as e:
    check("3-joint" in str(e), f"two angles for three joints raise: {e}")

# Table 3 from Python: the program's committed optimum (fits/table3.fit: the default starts, seed 1)
peaks = flexid.Peaks(3)
with open("datasets/table3.csv") as fp:
    for r in csv.DictReader(line for line in fp if not line.startswith("#")):
        peaks.add(r["config"], [r["theta1_deg"], r["theta2_deg"], r["theta3_deg"]], float(r["freq"]),
                  family=r["family"], locks=[int(j) for j in r["lock"].split()])
res = flexid.fit(arm, peaks, free=("k", "kt", "m", "jtip"), seed=1, bounds={"jtip": (0, 0.1)})
check(len(peaks) == 11 and res.unpaired == 0 and abs(res.rms - 0.0776) < 5e-4,
      f"Table 3 from Python: RMS {100 * res.rms:.2f}%, {res.unpaired} unpaired")
with open("fits/table3.params.csv") as fp:
    committed = {r["name"]: float(r["value"]) for r in csv.DictReader(fp)}
check(all(abs(res.values[n] / committed[n] - 1) < 1e-6 for n in committed),
      f"the program's committed optimum (fits/table3.params.csv): k {res.values['k']:.8f} / {committed['k']:.8f}")
check(abs(res.arm["k"] - res.values["k"]) < 1e-15 and np.all(np.isfinite(res.residuals)),
      "the fitted arm and the residuals come back")
print(f"{passed} passed, {failed} failed")
sys.exit(1 if failed else 0)
