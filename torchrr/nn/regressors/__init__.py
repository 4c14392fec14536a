"""Closed-form regressors (chapter 3, section 7.5) and their regularisation paths.

``REGRESSORS`` maps lower-case names to classes. Each class has ``regularisation`` (the
hyper-parameter its path sweeps), ``target`` (``"window"`` or ``"centre"``) and a ``path()``
classmethod returning a path that predicts a whole grid from one decomposition.
"""

from torchrr.nn.regressors.base import LatentRankError, LinearRegressor
from torchrr.nn.regressors.fir import (
    FIR,
    PENALTIES,
    FIRDifferenceTriangular,
    FIRPath,
    FIRRidge,
    FIRTriangular,
    fir_penalty,
)
from torchrr.nn.regressors.paths import (
    AlphaPath,
    LatentPath,
    RegularisationPath,
    alpha_grid,
    latent_grid,
)
from torchrr.nn.regressors.pcr import PCR, PCRPath
from torchrr.nn.regressors.plssvd import PLSSVD, PLSSVDPath
from torchrr.nn.regressors.ridge import Ridge, RidgePath
from torchrr.nn.regressors.sbtr import SBTR, SBTRPath

REGRESSORS: dict[str, type[LinearRegressor]] = {
    "pcr": PCR,
    "ridge": Ridge,
    "plssvd": PLSSVD,
    "sbtr": SBTR,
    "fir": FIR,
    "fir_ridge": FIRRidge,
    "fir_triangular": FIRTriangular,
    "fir_difference_triangular": FIRDifferenceTriangular,
}

__all__ = [
    "FIR",
    "FIRDifferenceTriangular",
    "FIRRidge",
    "FIRTriangular",
    "PCR",
    "PENALTIES",
    "PLSSVD",
    "REGRESSORS",
    "SBTR",
    "AlphaPath",
    "FIRPath",
    "LatentPath",
    "LatentRankError",
    "LinearRegressor",
    "PCRPath",
    "PLSSVDPath",
    "RegularisationPath",
    "Ridge",
    "RidgePath",
    "SBTRPath",
    "alpha_grid",
    "fir_penalty",
    "latent_grid",
]
