"""Fixes: the smallest change of a failing point into the region -- adaptive (gains)
or counterfactual (features) -- on a performance model (``fix``), the searches it
runs (``search``), how good they are (``evaluation``), and a fix drawn on a slice
(``figures``).
"""
