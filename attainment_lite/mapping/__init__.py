"""Sim to physical: the physical camera (``camera``) and image domain (``domain``),
the maps from latents to features (``maps``), the predictor from an image and gains
to p̂ (``predictor``), how good the maps are (``evaluation``) and the mapping
chapter's figures (``figures``).
"""
