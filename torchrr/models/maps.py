"""Neural maps over response windows: an MLP and a temporal convolution."""

from __future__ import annotations

from collections.abc import Sequence

from torch import Tensor, nn

import torchrr._checks as _checks
from torchrr.params import Params

__all__ = ["MLP", "TemporalConvMap"]

_ACTIVATIONS: dict[str, type[nn.Module]] = {
    "gelu": nn.GELU,
    "relu": nn.ReLU,
    "silu": nn.SiLU,
    "tanh": nn.Tanh,
}


def _activation(name: str) -> nn.Module:
    _checks.check_choice(name, "activation", _ACTIVATIONS)
    return _ACTIVATIONS[name]()


def _check_width(x: Tensor, expected: int, what: str) -> None:
    if not isinstance(x, Tensor):
        raise TypeError(f"x must be a torch.Tensor, got {type(x).__name__}.")
    if x.ndim < 1 or x.shape[-1] != expected:
        raise ValueError(
            f"x must have {expected} features in its last dim ({what}), got shape "
            f"{tuple(x.shape)}; check window_size and in_channels against the data."
        )


class MLP(Params, nn.Module):
    """Multi-layer perceptron over the flat window vector, with an optional linear skip.

    ``y = skip(x) + net(x)``: with ``linear_skip=True`` the map contains the linear direct
    inverse of chapter 3 as a special case (the last hidden layer starts at zero, so training
    starts from the linear part), and the hidden layers learn a nonlinear correction.

    Args:
        window_size: window length ``s`` in samples.
        in_channels: response channels ``o``.
        out_channels: drive channels ``q``.
        hidden: widths of the hidden layers; empty gives a linear map.
        activation: one of ``gelu, relu, silu, tanh``.
        dropout: dropout probability after each hidden activation.
        linear_skip: add a linear layer from input to output in parallel.

    Shape:
        - Input: ``(..., o*s)`` channel-major windows, as :class:`torchrr.nn.Window` gives.
        - Output: ``(..., q*s)``.

    Example:
        >>> mlp = MLP(window_size=50, in_channels=2, out_channels=1, hidden=(64,))
        >>> mlp(torch.randn(8, 31, 100)).size()
        torch.Size([8, 31, 50])
    """

    def __init__(
        self,
        window_size: int,
        in_channels: int,
        out_channels: int,
        *,
        hidden: Sequence[int] = (256,),
        activation: str = "gelu",
        dropout: float = 0.0,
        linear_skip: bool = True,
    ) -> None:
        super().__init__()
        self.window_size = _checks.check_int(window_size, "window_size", minimum=1)
        self.in_channels = _checks.check_int(in_channels, "in_channels", minimum=1)
        self.out_channels = _checks.check_int(out_channels, "out_channels", minimum=1)
        self.in_features = self.in_channels * self.window_size
        self.out_features = self.out_channels * self.window_size
        dropout = _checks.check_positive(dropout, "dropout", allow_zero=True)
        if dropout >= 1:
            raise ValueError(f"dropout must be < 1, got {dropout}.")
        widths = [_checks.check_int(h, "hidden width", minimum=1) for h in hidden]
        _activation(activation)
        self.activation = activation
        self.hidden = tuple(widths)
        self.dropout = dropout
        self.linear_skip = bool(linear_skip)
        layers: list[nn.Module] = []
        width = self.in_features
        for h in widths:
            layers += [nn.Linear(width, h), _activation(activation)]
            if dropout > 0:
                layers.append(nn.Dropout(dropout))
            width = h
        last = nn.Linear(width, self.out_features)
        if widths and linear_skip:
            # The correction starts at zero, so the first steps fit the linear part.
            nn.init.zeros_(last.weight)
            nn.init.zeros_(last.bias)
        layers.append(last)
        self.net = nn.Sequential(*layers)
        self.skip = (
            nn.Linear(self.in_features, self.out_features, bias=False)
            if linear_skip and widths
            else None
        )

    def forward(self, x: Tensor) -> Tensor:
        _check_width(x, self.in_features, f"in_channels * window_size = {self.in_features}")
        y = self.net(x)
        return y if self.skip is None else y + self.skip(x)

    def extra_repr(self) -> str:
        return (
            f"window_size={self.window_size}, in_channels={self.in_channels}, "
            f"out_channels={self.out_channels}"
        )


class TemporalConvMap(Params, nn.Module):
    """Temporal convolution over the window: the flat vector is read as ``(o, s)`` channels.

    The window vector ``(..., o*s)`` is reshaped to ``(N, o, s)`` (the channel-major column
    order of eq. 5.5), passed through ``Conv1d`` blocks with dilations ``1, 2, 4, ...`` and
    "same" padding, and projected to ``q`` channels, then flattened back to ``(..., q*s)``.
    The weights are shared along the window, so the map is a learned nonlinear, non-causal
    filter whose receptive field is ``1 + (kernel_size - 1) * sum(dilations)`` samples,
    with far fewer parameters than a dense map over the window. An optional linear skip
    over the whole window keeps the dense linear direct inverse available.

    Args:
        window_size: window length ``s`` in samples.
        in_channels: response channels ``o``.
        out_channels: drive channels ``q``.
        channels: feature channels of each convolution block.
        kernel_size: odd kernel length in samples.
        layers: number of dilated convolution blocks.
        activation: one of ``gelu, relu, silu, tanh``.
        linear_skip: add a dense linear layer from input to output in parallel.

    Shape:
        - Input: ``(..., o*s)``.
        - Output: ``(..., q*s)``.

    Example:
        >>> conv = TemporalConvMap(window_size=50, in_channels=2, out_channels=1)
        >>> conv(torch.randn(8, 31, 100)).size()
        torch.Size([8, 31, 50])
    """

    def __init__(
        self,
        window_size: int,
        in_channels: int,
        out_channels: int,
        *,
        channels: int = 32,
        kernel_size: int = 9,
        layers: int = 4,
        activation: str = "gelu",
        linear_skip: bool = False,
    ) -> None:
        super().__init__()
        self.window_size = _checks.check_int(window_size, "window_size", minimum=1)
        self.in_channels = _checks.check_int(in_channels, "in_channels", minimum=1)
        self.out_channels = _checks.check_int(out_channels, "out_channels", minimum=1)
        channels = _checks.check_int(channels, "channels", minimum=1)
        kernel_size = _checks.check_int(kernel_size, "kernel_size", minimum=1)
        if kernel_size % 2 == 0:
            raise ValueError(
                f"kernel_size must be odd so that 'same' padding is symmetric, got {kernel_size}."
            )
        n_layers = _checks.check_int(layers, "layers", minimum=1)
        _activation(activation)
        self.channels, self.kernel_size, self.layers = channels, kernel_size, n_layers
        self.activation, self.linear_skip = activation, bool(linear_skip)
        blocks: list[nn.Module] = []
        width = self.in_channels
        for i in range(n_layers):
            dilation = 2**i
            blocks += [
                nn.Conv1d(
                    width,
                    channels,
                    kernel_size,
                    padding=dilation * (kernel_size - 1) // 2,
                    dilation=dilation,
                ),
                _activation(activation),
            ]
            width = channels
        last = nn.Conv1d(width, self.out_channels, 1)
        if linear_skip:
            # As in MLP: the convolution starts as a zero correction of the linear skip.
            nn.init.zeros_(last.weight)
            nn.init.zeros_(last.bias)
        blocks.append(last)
        self.net = nn.Sequential(*blocks)
        self.receptive_field = 1 + (kernel_size - 1) * (2**n_layers - 1)
        d_in, d_out = self.in_channels * self.window_size, self.out_channels * self.window_size
        self.skip = nn.Linear(d_in, d_out, bias=False) if linear_skip else None

    def forward(self, x: Tensor) -> Tensor:
        width = self.in_channels * self.window_size
        _check_width(x, width, f"in_channels * window_size = {width}")
        lead = x.shape[:-1]
        h = x.reshape(-1, self.in_channels, self.window_size)
        y = self.net(h).reshape(*lead, self.out_channels * self.window_size)
        return y if self.skip is None else y + self.skip(x)

    def extra_repr(self) -> str:
        return (
            f"window_size={self.window_size}, in_channels={self.in_channels}, "
            f"out_channels={self.out_channels}, receptive_field={self.receptive_field}"
        )
