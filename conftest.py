"""Collection rules for the doctests of the package (``--doctest-modules`` over ``crane_control``).

A module that imports an optional dependency at import time cannot be collected without it: its doctests are
skipped when that dependency is not installed (``pip install ".[test]"`` installs all of them).
"""

import importlib.util

# optional dependency -> the modules that import it at import time (patterns relative to this directory)
OPTIONAL_IMPORTS = {
    "cranebench": ["crane_control/*cranebench*"],
}

collect_ignore_glob = [
    pattern
    for package, patterns in OPTIONAL_IMPORTS.items()
    if importlib.util.find_spec(package) is None
    for pattern in patterns
]
