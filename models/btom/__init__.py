"""Beliefs and desires: Baker et al. (2017)'s food-truck experiments (BToM), Experiments 1 and 2."""
