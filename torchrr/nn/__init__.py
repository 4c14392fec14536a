"""Modules: windowing, merging and scaling layers (and the regressors) that hold
configuration and fitted buffers and delegate to :mod:`torchrr.functional`."""

from torchrr.nn.layers import ADA, Merge, Window
from torchrr.nn.regressors import FIR, PCR, PLSSVD, REGRESSORS, SBTR, Ridge  # noqa: F401
from torchrr.nn.scaling import Standardize

__all__ = ["ADA", "Merge", "Standardize", "Window"]
