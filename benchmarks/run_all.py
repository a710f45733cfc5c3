"""`make bench`: every benchmark in turn; each writes its CSV to benchmarks/results/."""

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCRIPTS = ("env_step.py", "update_time.py", "eecl_cost.py", "eecl_grid_crossover.py", "throughput.py", "late_training.py",
           "eecl_share.py", "td3_parity.py", "sweep_scaling.py", "reset_cost.py", "authors_step.py", "calibration.py")
for script in SCRIPTS:
    print(f"== {script}", flush=True)
    subprocess.run([sys.executable, str(HERE / script)], check=True)
print("== the targets", flush=True)
subprocess.run([sys.executable, str(HERE / "targets.py")], check=True)
