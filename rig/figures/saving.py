"""Writing a figure: the one place that lays out, saves and closes a Matplotlib figure (headless Agg), with
a storage failure as one line naming the file."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: never needs a display
import matplotlib.pyplot as plt  # noqa: E402


def save_figure(fig, path: Path, dpi: int = 110) -> Path:
    """Lay out ``fig``, save it as ``path`` (folders created) and close it, whatever happens."""
    from rig.errors import storage_error

    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.tight_layout()
        fig.savefig(path, dpi=dpi)
    except OSError as exc:
        raise storage_error(exc, f"figure {str(path)!r}") from None
    finally:
        plt.close(fig)
    return path
