"""Pictures a person would rather look at than read: scans, plans, confusion matrices, sweeps.

Every function takes plain arrays or tables and writes a PNG atomically (through
:func:`orthobim.io.atomic_path`); nothing here computes method results, and nothing calls
``plt.show()``. matplotlib runs on the non-interactive Agg backend.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
