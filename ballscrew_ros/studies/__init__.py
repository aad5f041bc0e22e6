"""Experiments on the pure core: the open-loop plant (presliding, break-away, Stribeck), the §7 two-axis circle,
and the network delay × loss × controller grid."""
