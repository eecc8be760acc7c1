"""The performance model and its attainment regions: the GP (``performance_model``),
the book's reference model on the committed sweep (``reference_model``), region
slices (``slices``), their figures (``figures``) and the live slicer (``widgets``).
"""
