"""Open numpy model of Chen, Dave, McAvoy & Luyben's (2003) whole VAM plant (issue 10).

Batched over a leading axis of n plants; W3's 246 states, 26 MVs and 43 measurements, in W3's
units (kmol/min, degC, psia, kmol, kcal/min, minutes). The equations and sources are in
``docs/research/vam-plant-model.md``; every module cites W1 (Luyben & Tyreus 1998), W2 (Chen et
al. 2003), W3 (``ccode/<file>`` of Chen & Dave's C model) and W3s (their test script).
"""
