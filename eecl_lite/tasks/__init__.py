"""The registered tasks, one file each (``eecl_lite.task`` says what an entry owns).

Importing this package registers them; ``eecl_lite/__init__.py`` does, so every config sees the
full registry. Adding a task is its file here and its line below.
"""

from eecl_lite.tasks import lift  # noqa: F401  (registration: the study's Lift, robosuite 1.5.2)
from eecl_lite.tasks import lift_authors  # noqa: F401  (the paper's own setting, robosuite 1.4.0)
from eecl_lite.tasks import gymnasium_task  # noqa: F401  (any registered Gymnasium id)
