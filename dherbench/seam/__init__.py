"""The one place where dherbench touches the internals of the libraries it builds on.

stable-baselines3 (``seam.sb3``) and gymnasium-robotics (``seam.robotics``)
have private attributes and hook methods that our subclasses read, write or
override. A release that renames one would otherwise break a run silently
(an override that is never called) or make a resume inexact. Each module here
names every such private once, checks at import that it still exists, and
fails with one line naming the installed and the supported version if not.
Nothing else in dherbench spells a library's private name.

The two halves are separate modules so that importing the tasks (MuJoCo)
never imports torch.
"""

from __future__ import annotations


class SeamError(ImportError):
    """An installed library lacks a private attribute or hook that dherbench relies on."""


def check(library: str, installed: str, supported: str, owner: type, names: tuple[str, ...]) -> None:
    """Raise ``SeamError`` (one line) if ``owner`` lacks any of ``names``."""
    missing = [name for name in names if not hasattr(owner, name)]
    if missing:
        raise SeamError(
            f"{library} {installed} lacks {', '.join(f'{owner.__name__}.{n}' for n in missing)}, which dherbench "
            f"relies on; supported: {library} {supported}"
        )


def missing_attribute(library: str, installed: str, supported: str, owner: object, name: str) -> SeamError:
    return SeamError(f"{library} {installed}: {type(owner).__name__} has no attribute {name!r}, which dherbench "
                     f"relies on; supported: {library} {supported}")
