"""The old name of ``python -m fmus.toolkit.model_exchange hold`` (until 0.3.0).

The command ``python -m fmus.native_variants hold IN.csv OUT.csv`` keeps working,
with one deprecation line on stderr; the module has nothing else.
"""

from __future__ import annotations

import sys

__all__: list[str] = []

if __name__ == "__main__":
    from fmus.toolkit.model_exchange import main

    print("tora-cosim: 'python -m fmus.native_variants' is now 'python -m fmus.toolkit.model_exchange';"
          " the old name goes in 0.3.0", file=sys.stderr)
    main(sys.argv[1:], usage="usage: python -m fmus.toolkit.model_exchange hold IN.csv OUT.csv")
