"""The window specification: how signals are cut into windows and merged back.

One small frozen object holds everything that windowing and merging share: the window
length, the stride, the merge method, the value of samples no window covers, and the target
layout of the map (whole windows, or the sample at each window's centre). The pipeline, the
regularisation paths, :func:`~torchrr.functional.merge` and the low-rank ADA all read it.
"""

from __future__ import annotations

from dataclasses import dataclass

from torchrr._checks import check_choice, check_int, check_real

__all__ = [
    "BLOCK_MERGES",
    "EDGE",
    "MERGE_METHODS",
    "TARGETS",
    "WindowSpec",
    "check_fill",
    "check_merge_stride",
]

#: Valid merge methods of :func:`torchrr.functional.merge`: the window merges of chapter 5
#: and ``"centre"``, which places one predicted sample per window.
MERGE_METHODS: tuple[str, ...] = (
    "none",
    "first",
    "middle",
    "last",
    "average",
    "sigmoid",
    "ada",
    "centre",
)

#: Methods that take ``stride`` samples from every window: they leave gaps if stride > size.
BLOCK_MERGES: tuple[str, ...] = ("first", "middle", "last", "average", "sigmoid")

#: Target layouts of a map: ``"window"`` predicts whole drive windows (merged by ``merge``);
#: ``"centre"`` predicts the drive sample at each window's centre (the FIR models of
#: section 7.5), placed by the ``"centre"`` merge.
TARGETS: tuple[str, ...] = ("window", "centre")

#: ``fill`` value that fills the samples no window's merge rule gives from the nearest
#: prediction instead of a constant (see :func:`torchrr.functional.fill_edges`).
EDGE = "edge"


def check_fill(fill: object) -> float | str:
    """Validate a ``fill``: a finite real number, or :data:`EDGE`; returns ``float`` or it."""
    if isinstance(fill, str):
        if fill != EDGE:
            raise ValueError(f"fill must be a real number or {EDGE!r}, got {fill!r}.")
        return EDGE
    if isinstance(fill, bool) or not isinstance(fill, (int, float)):
        raise TypeError(f"fill must be a real number or {EDGE!r}, got {type(fill).__name__}.")
    return check_real(fill, "fill")


def check_merge_stride(method: str, size: int, stride: int) -> tuple[str, int, int]:
    """Validate a merge method with its window size and stride (raises ``ValueError``)."""
    method = check_choice(method, "merge method", MERGE_METHODS)
    size = check_int(size, "size", minimum=1)
    stride = check_int(stride, "stride", minimum=1)
    if method == "none" and stride != size:
        raise ValueError(
            f"Merge method 'none' needs non-overlapping windows (stride == size, section 1.7), "
            f"got stride={stride}, size={size}; use stride={size} or a method for overlapping "
            "windows such as 'ada'."
        )
    if method in BLOCK_MERGES and stride > size:
        raise ValueError(
            f"Merge method {method!r} takes `stride` samples from each window, so it needs "
            f"stride <= size, got stride={stride} > size={size}; use a smaller stride, or "
            "'ada' / 'centre' (which leave gaps, filled as `fill` says)."
        )
    return method, size, stride


@dataclass(frozen=True)
class WindowSpec:
    """Window length, stride, merge, fill and target layout (chapter 5).

    Construction resolves the combinations that have one meaning: merge ``"none"`` always
    uses non-overlapping windows (section 1.7, ``stride = size``), and a ``"centre"`` target
    is always merged by placing centre samples. Combinations that cannot work raise
    ``ValueError`` here, before any data are seen.

    Args:
        size: window length ``s_w`` in samples.
        stride: window step ``s_tau``; default 1, and ``size`` for merge ``"none"``.
        merge: one of ``none, first, middle, last, average, sigmoid, ada``.
        fill: value of drive samples that no window's merge rule gives, or ``"edge"``:
            those at the record's ends from the outermost windows' own predictions and
            the rest from the nearest merged sample (:func:`~torchrr.functional.fill_edges`).
        target: ``"window"`` or ``"centre"`` (see :data:`TARGETS`).

    Example:
        >>> WindowSpec(10, merge="none")
        WindowSpec(size=10, stride=10, merge='none', fill=0.0, target='window')
        >>> WindowSpec(11, target="centre").merge
        'centre'
    """

    size: int
    stride: int | None = None
    merge: str = "ada"
    fill: float | str = 0.0
    target: str = "window"

    def __post_init__(self) -> None:
        size = check_int(self.size, "window_size", minimum=1)
        target = check_choice(self.target, "target", TARGETS)
        merge = self.merge
        if merge == "centre" and target != "centre":
            raise ValueError(
                "merge='centre' needs a map that predicts window centres (an FIR model); "
                "use 'ada' or another window merge."
            )
        window_merges = [m for m in MERGE_METHODS if m != "centre"]
        merge = "centre" if target == "centre" else check_choice(merge, "merge", window_merges)
        stride = self.stride
        if merge == "none":
            if stride not in (None, size):
                raise ValueError(
                    f"merge='none' needs stride == window_size ({size}), got stride={stride}; "
                    "leave stride unset or use an overlapping merge."
                )
            stride = size
        stride = 1 if stride is None else check_int(stride, "stride", minimum=1)
        check_merge_stride(merge, size, stride)
        for name, value in (("size", size), ("stride", stride), ("merge", merge)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "target", target)
        object.__setattr__(self, "fill", check_fill(self.fill))

    @property
    def predicts_centre(self) -> bool:
        """True when the map predicts one drive sample per window (``target="centre"``)."""
        return self.target == "centre"

    def target_width(self, channels: int) -> int:
        """Columns of the map's output for ``channels`` drive channels."""
        return channels if self.predicts_centre else channels * self.size
