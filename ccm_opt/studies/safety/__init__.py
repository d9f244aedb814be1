"""Safety assessment under uncertainty: how safe a law is over the encounters it will meet.

The detect-and-avoid community's questions, asked of ccm_opt's laws: statistical encounter
models and encounters read from files, the near mid-air collision and DO-365 well-clear per
encounter (mitigated and unmitigated), probabilities and risk ratios with their confidence
intervals, rare events by adaptive importance sampling, and radii sized for a risk.
"""

__all__: list[str] = []
