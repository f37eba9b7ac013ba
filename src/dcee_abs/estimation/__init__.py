"""Estimation: the Regularized Particle Filter of Section III, from small parts.

Roles, one verb each: the prediction model ``predict``s, the likelihood
weighs (``log_likelihood``), resamplers ``resample``, the threshold gives
``gain``, the regulariser ``regularise``s, the move ``move``s, the
retrogressive trigger ``fires``.  :class:`RegularizedParticleFilter` composes
them and ``step``s once per measurement.
"""

from .health import EdgeMonitor, LostMonitor
from .likelihood import GaussianLikelihood
from .mcmc import MetropolisHastingsMove
from .model import DoubleCornerModel
from .particles import (COL, FIELDS, ParticleSet, effective_sample_size, weighted_covariance,
                        weighted_mean)
from .prior import MIXED_PRIOR, MixturePrior, UniformPrior, physical
from .regularisation import GaussianKernelRegulariser, bandwidth, lower_factor
from .resampling import (RESAMPLERS, MultinomialResampler, ResidualResampler,
                         StratifiedResampler, SystematicResampler)
from .retrogressive import TRIGGERS, InnovationTrigger, PeakForceUncertaintyTrigger
from .rpf import Posterior, RegularizedParticleFilter
from .threshold import AdaptiveThreshold

__all__ = [
    "RegularizedParticleFilter", "Posterior", "ParticleSet", "FIELDS", "COL",
    "DoubleCornerModel", "UniformPrior", "MixturePrior", "MIXED_PRIOR", "physical",
    "GaussianLikelihood",
    "StratifiedResampler", "SystematicResampler", "MultinomialResampler", "ResidualResampler",
    "RESAMPLERS", "AdaptiveThreshold", "GaussianKernelRegulariser", "bandwidth", "lower_factor",
    "MetropolisHastingsMove", "PeakForceUncertaintyTrigger", "InnovationTrigger", "TRIGGERS",
    "effective_sample_size", "weighted_covariance", "weighted_mean", "LostMonitor",
    "EdgeMonitor",
]
