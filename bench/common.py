"""What the bench/ scripts share: code trees named on the command line, and saving a figure.

    from common import code_trees, save_figure   # bench/ is sys.path[0] when a script runs
"""

from __future__ import annotations

from pathlib import Path


def code_trees(specs: list[str]) -> dict[str, Path]:
    """{LABEL: resolved ROOT} from ``--code LABEL=ROOT ...`` (e.g. before=../base after=.).

    A spec without '=' or with an empty label or root is a ValueError naming it."""
    trees = {}
    for spec in specs:
        label, sep, root = spec.partition("=")
        if not sep or not label or not root:
            raise ValueError(f"--code {spec!r}: expected LABEL=ROOT (e.g. before=../base)")
        trees[label] = Path(root).resolve()
    return trees


def save_figure(fig, path: Path, dpi: int = 120) -> None:
    """Lay out, write (PNG at ``dpi``) and close ``fig``."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
