"""The registered methods, one file each (``eecl_lite.method`` says what an entry owns).

Importing this package registers them; ``eecl_lite/__init__.py`` does, so every config sees the
full registry. Adding a method is its file here and its line below.
"""

from eecl_lite.methods import td3  # noqa: F401  (registration: plain TD3)
from eecl_lite.methods import eecl  # noqa: F401  (the paper's EECL)
from eecl_lite.methods import authors_code  # noqa: F401  (the authors' public code)
from eecl_lite.methods import decay_only  # noqa: F401  (the control: EECL's schedule, no novelty test)
from eecl_lite.methods import rnd  # noqa: F401  (random network distillation)
