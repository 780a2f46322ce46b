"""Kernels and weighted kernel density estimates on ``SE(3) × R^d`` (pure core, log space)."""

from pioneer_push_predictor.density.errors import DensityError
from pioneer_push_predictor.density.kde import (
    DEFAULT_CUTOFF,
    GaussianBlock,
    ProductKDE,
    QuaternionBlock,
    logsumexp_rows,
    normalize_log_weights,
)
from pioneer_push_predictor.density.kernels import (
    LOG_S3_AREA,
    angle_from_kappa,
    kappa_from_angle,
    log_antipodal_vmf,
    log_antipodal_vmf_from_dot,
    log_gaussian,
    log_vmf_normalizer,
    sample_antipodal_vmf,
    sample_vmf_about_identity,
    scott_bandwidth,
)

__all__ = [
    "DEFAULT_CUTOFF",
    "LOG_S3_AREA",
    "DensityError",
    "GaussianBlock",
    "ProductKDE",
    "QuaternionBlock",
    "angle_from_kappa",
    "kappa_from_angle",
    "log_antipodal_vmf",
    "log_antipodal_vmf_from_dot",
    "log_gaussian",
    "log_vmf_normalizer",
    "logsumexp_rows",
    "normalize_log_weights",
    "sample_antipodal_vmf",
    "sample_vmf_about_identity",
    "scott_bandwidth",
]
