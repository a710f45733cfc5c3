"""The benchmark scripts' bookkeeping (their timings are measured by `make bench`, never in tests)."""

import importlib.util

from eecl_lite.experiments import ROOT


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_late_training_keeps_one_measurement_per_cpu_type(tmp_path):
    late = _script("late_training")
    xeon = {"machine": "Linux x86_64, Intel(R) Xeon(R) Processor, 2 cores", "step": 428_500}  # written before cpu_type existed
    epyc = {"cpu_type": "x86_64, AMD EPYC", "step": 139_500}
    again = {"cpu_type": "x86_64, AMD EPYC", "step": 200_000}
    assert late.merged([xeon], epyc) == [epyc, xeon]  # another type: both kept, in CPU-type order
    assert late.merged([epyc, xeon], again) == [again, xeon]  # the same type: replaced, the other kept
    assert late.measurements(tmp_path / "missing.json") == []
