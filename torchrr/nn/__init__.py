"""Modules: windowing, merging and scaling layers and the closed-form regressors, which hold
configuration and fitted buffers and delegate to :mod:`torchrr.functional`."""

from torchrr.nn.layers import ADA, Merge, Window
from torchrr.nn.regressors import (
    FIR,
    PCR,
    PLSSVD,
    REGRESSORS,
    SBTR,
    FIRDifferenceTriangular,
    FIRRidge,
    FIRTriangular,
    Ridge,
)
from torchrr.nn.scaling import Standardize

__all__ = [
    "ADA",
    "FIR",
    "FIRDifferenceTriangular",
    "FIRRidge",
    "FIRTriangular",
    "Merge",
    "PCR",
    "PLSSVD",
    "REGRESSORS",
    "Ridge",
    "SBTR",
    "Standardize",
    "Window",
]
