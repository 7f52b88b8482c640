"""``python -m experiments.league``: the league's command line (``experiments.league.runner``).

The runner is imported as a module, not run as ``__main__``: Ray pickles functions and classes of
``__main__`` by value, and workers could not resolve their globals.
"""

import sys

from experiments.league.runner import main

if __name__ == "__main__":
    sys.exit(main())
