"""ctest entry of the plotting module's tests: exit 77 (ctest SKIP_RETURN_CODE) when this python
has no matplotlib or pytest, else pytest's own exit code."""
import os
import sys

SKIP = 77
try:
    import matplotlib  # noqa: F401
    import pytest
except ImportError as e:
    print(f"SKIP: {e.name} is not installed for {sys.executable} (Debian: python3-matplotlib, python3-pytest)")
    sys.exit(SKIP)

here = os.path.dirname(os.path.abspath(__file__))
sys.exit(pytest.main(["-p", "no:cacheprovider", "-q", "-rs", here] + sys.argv[1:]))
