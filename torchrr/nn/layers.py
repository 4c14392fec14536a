"""Windowing and merging layers: thin modules that hold configuration and delegate to
:mod:`torchrr.functional`."""

from __future__ import annotations

from torch import Tensor, nn

import torchrr.functional as Fr
from torchrr._checks import check_choice, check_int
from torchrr.functional.spec import check_fill

__all__ = ["ADA", "Merge", "Window"]


class Window(nn.Module):
    """Cut signals into (overlapping) windows, one window per row (eqs. 1.9, 5.4-5.5).

    See :func:`torchrr.functional.unfold`.

    Args:
        size: Window length s_w in samples.
        stride: Step s_tau between window starts in samples. Default: ``1``.

    Shape:
        - Input: ``(B, C, m)``.
        - Output: ``(B, n, C * size)`` with ``n = floor((m - size) / stride) + 1``.

    Example:
        >>> window = Window(10, stride=2)
        >>> window
        Window(size=10, stride=2)
        >>> window(torch.randn(4, 3, 100)).size()
        torch.Size([4, 46, 30])
    """

    def __init__(self, size: int, stride: int = 1) -> None:
        super().__init__()
        self.size = check_int(size, "size", minimum=1)
        self.stride = check_int(stride, "stride", minimum=1)

    def forward(self, x: Tensor) -> Tensor:
        return Fr.unfold(x, self.size, self.stride)

    def extra_repr(self) -> str:
        return f"size={self.size}, stride={self.stride}"


class Merge(nn.Module):
    """Merge window predictions back into signals (eqs. 5.6-5.15).

    See :func:`torchrr.functional.merge` for what each method takes from each window and
    :func:`torchrr.functional.coverage` for the samples that hold ``fill``.

    ``channels`` and ``length`` may be fixed here, passed to :meth:`forward`, or left out: then
    ``channels = Y.shape[-1] // size`` (``Y.shape[-1]`` for ``"centre"``) and
    ``length = (n - 1) * stride + size``, the shortest signal that gives ``n`` windows. So
    ``nn.Sequential(Window(s), map, Merge("ada", s))`` maps ``(B, C, m)`` to ``(B, q, m')``
    with ``m' = m`` whenever ``(m - s)`` is a multiple of the stride (always at stride 1);
    pass ``length=m`` to recover the dropped tail as ``fill``.

    The forward pass has no data-dependent control flow, so it works under ``torch.compile``
    (``fullgraph=True``) and ``torch.jit.trace``; a trace is specialised to the traced input
    shape (the shape checks emit ``TracerWarning``).

    Args:
        method: One of :data:`torchrr.functional.MERGE_METHODS`.
        size: Window length s_w in samples.
        stride: Step s_tau between windows in samples. Default: ``1``.
        channels: Number of merged channels q; inferred from ``Y`` when ``None``.
        length: Length of the merged signal; inferred when ``None``.
        fill: Value of samples that no window predicts, or ``"edge"``
            (:func:`torchrr.functional.fill_edges`). Default: ``0.0``.

    Shape:
        - Input: ``(B, n, channels * size)``, or ``(B, n, channels)`` for ``"centre"``.
        - Output: ``(B, channels, length)``.

    Example:
        >>> merge = Merge("middle", 10, stride=2, channels=3)
        >>> merge
        Merge(method='middle', size=10, stride=2, channels=3)
        >>> merge(torch.randn(4, 46, 30)).size()
        torch.Size([4, 3, 100])
        >>> merge(torch.randn(4, 46, 30), length=101).size()
        torch.Size([4, 3, 101])
    """

    def __init__(
        self,
        method: str,
        size: int,
        stride: int = 1,
        *,
        channels: int | None = None,
        length: int | None = None,
        fill: float | str = 0.0,
    ) -> None:
        super().__init__()
        self.method = check_choice(method, "merge method", Fr.MERGE_METHODS)
        self.size = check_int(size, "size", minimum=1)
        self.stride = check_int(stride, "stride", minimum=1)
        self.channels = None if channels is None else check_int(channels, "channels", minimum=1)
        self.length = None if length is None else check_int(length, "length", minimum=1)
        self.fill = check_fill(fill)
        # Fail at construction, not at the first batch, for a stride the method cannot use.
        Fr.coverage(self.method, size=self.size, stride=self.stride, length=self.size)

    def forward(self, Y: Tensor, length: int | None = None) -> Tensor:
        if Y.ndim != 3:
            raise ValueError(
                f"Y must be 3-D (B, n, channels * size), got shape {tuple(Y.shape)}; use Y[None] "
                "to add a batch."
            )
        channels = self.channels
        if channels is None:
            width = Y.shape[-1]
            per_channel = 1 if self.method == "centre" else self.size
            if width % per_channel != 0:
                raise ValueError(
                    f"Y has {width} columns, not a multiple of size={self.size}; cannot infer "
                    "the channel count: pass channels=..."
                )
            channels = width // per_channel
        if length is None:
            length = self.length
        if length is None:
            length = (Y.shape[1] - 1) * self.stride + self.size
        return Fr.merge(
            Y,
            self.method,
            size=self.size,
            stride=self.stride,
            channels=channels,
            length=length,
            fill=self.fill,
        )

    def extra_repr(self) -> str:
        s = f"method={self.method!r}, size={self.size}, stride={self.stride}"
        if self.channels is not None:
            s += f", channels={self.channels}"
        if self.length is not None:
            s += f", length={self.length}"
        if self.fill != 0.0:
            s += f", fill={self.fill!r}"
        return s


class ADA(Merge):
    """AntiDiagonal Averaging (Hankelization, eq. 5.15): ``Merge("ada", ...)``.

    Every sample is the mean of all window entries that predict it, ``fold(Y) / fold(ones)``;
    any stride works (section 5.5), gaps of ``stride > size`` hold ``fill``.

    Args:
        size: Window length s_w in samples.
        stride: Step s_tau between windows in samples. Default: ``1``.
        channels: Number of merged channels q; inferred from ``Y`` when ``None``.
        length: Length of the merged signal; inferred as ``(n - 1) * stride + size`` when
            ``None``.
        fill: Value of samples that no window predicts, or ``"edge"``
            (:func:`torchrr.functional.fill_edges`). Default: ``0.0``.

    Shape:
        - Input: ``(B, n, channels * size)``.
        - Output: ``(B, channels, length)``.

    Example:
        >>> model = nn.Sequential(Window(10), nn.Linear(30, 20), ADA(10, channels=2))
        >>> model(torch.randn(4, 3, 100)).size()
        torch.Size([4, 2, 100])
    """

    def __init__(
        self,
        size: int,
        stride: int = 1,
        *,
        channels: int | None = None,
        length: int | None = None,
        fill: float | str = 0.0,
    ) -> None:
        super().__init__("ada", size, stride, channels=channels, length=length, fill=fill)

    def extra_repr(self) -> str:
        return super().extra_repr().replace("method='ada', ", "")
