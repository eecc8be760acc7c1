"""Learned features: on-board camera images, the Beta-VAE, the committed (pretrained)
model, the latent read-out of ice and angle, and the features chapter's figures.

Modules: ``images``, ``vae``, ``pretrained``, ``readout``, ``figures``. torch is
imported with ``vae``, not by importing this package.
"""
