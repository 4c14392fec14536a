"""Dead-time padding (dissertation section 4.1.4)."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from torchrr._checks import check_fs, check_positive, check_real, check_signal


def pad(
    x: Tensor,
    dead_time: float | Sequence[float],
    fs: float,
    *,
    value: str | float = "edge",
) -> tuple[Tensor, Tensor]:
    r"""Prepend and append a constant dead time, and return a mask of the original samples.

    Section 4.1.4: windowing truncates some samples at the ends of a record, so a dead
    time is added before and after every signal and left out of the cost function and of
    the reported accuracy. With ``value="edge"`` the dead time holds the first and the
    last sample, so the padded signal has no jump and padded signals can be concatenated
    end to end; a number holds that constant at both ends instead (e.g. ``0.0`` for a
    drive at rest). Use the mask to score only the original samples, e.g.
    ``mffe(z[..., mask], z_hat[..., mask])``, or ``padded[..., mask]`` to undo the padding.

    Args:
        x: batch-first signals, finite.
        dead_time: seconds to add at each end, ``>= 0``, or ``(before, after)``. Each is
            rounded to ``round(dead_time * fs)`` samples.
        fs: sampling rate in Hz, ``> 0``.
        value: ``"edge"`` or a finite constant.

    Returns:
        ``(padded, mask)``: the padded signals, in the dtype and device of ``x``, and a
        bool mask, True on the original samples.

    Shape:
        - x: :math:`(B, C, m)`.
        - padded: :math:`(B, C, m_p)` with :math:`m_p = p_0 + m + p_1`, where
          :math:`p_i` = ``round(dead_time_i * fs)``.
        - mask: :math:`(m_p,)`, on the device of ``x``.

    Example:
        >>> padded, mask = pad(torch.ones(2, 1, 10, dtype=torch.float64), 0.5, 10.0)
        >>> padded.shape, int(mask.sum())
        (torch.Size([2, 1, 20]), 10)
    """
    check_signal(x, "x")
    fs = check_fs(fs)
    if isinstance(dead_time, Sequence) and not isinstance(dead_time, str):
        if len(dead_time) != 2:
            raise ValueError(f"dead_time must be a number or (before, after), got {dead_time!r}.")
        before, after = dead_time
    else:
        before = after = dead_time
    p0 = round(check_positive(before, "dead_time", allow_zero=True) * fs)
    p1 = round(check_positive(after, "dead_time", allow_zero=True) * fs)
    b, c, m = x.shape
    if isinstance(value, str):
        if value != "edge":
            raise ValueError(f"value must be 'edge' or a number, got {value!r}.")
        head = x[..., :1].expand(b, c, p0)
        tail = x[..., -1:].expand(b, c, p1)
    else:
        const = check_real(value, "value")
        head = x.new_full((b, c, p0), const)
        tail = x.new_full((b, c, p1), const)
    padded = torch.cat((head, x, tail), dim=-1)
    mask = torch.zeros(p0 + m + p1, dtype=torch.bool, device=x.device)
    mask[p0 : p0 + m] = True
    return padded, mask
