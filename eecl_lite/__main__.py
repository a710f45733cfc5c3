import os

# One BLAS thread per training process, set before numpy loads: numpy's OpenBLAS otherwise
# spreads each small matrix-vector product of the novelty test over both cores, which made it
# about 5x slower here (and runs are parallelised as separate processes anyway).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import sys  # noqa: E402

from eecl_lite.cli import main  # noqa: E402

sys.exit(main())
