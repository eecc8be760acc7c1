"""Beta-VAE on the on-board camera images: model, training, encoding, traversals, latent choice.

The paper (Smith & Ramamoorthy, §III-A) learns its features with a Beta-VAE: latent
dimension 32, β = 20, five convolutional layers with batch normalisation, ReLU and
dropout 0.5 in encoder and decoder.  One latent is then picked for ice and one for
the ramp's steepness.  Here the pick is automatic, by the mutual information between
each latent's posterior mean and each generating factor and a MIG-style gap
(Chen et al. 2018): a factor gets a latent only when one latent clearly carries more
information about it than any other; otherwise it gets ``None`` and the latent can be
picked by hand (:func:`by_hand`).

torch is imported with this module; the rest of the package does not need it.
"""

from __future__ import annotations

import hashlib
import io
import os
from pathlib import Path
import pickle
import time

import numpy as np
import pandas as pd
import torch
from torch import nn
from torch.nn import functional as F
from tqdm.auto import tqdm

from ..atomic import atomic_write
from ..runs.provenance import check_digest, provenance_path, read_sidecar
from ..validation import check_positive_int, check_real
from .factors import check_latent_index

__all__ = ["BetaVAE", "train_vae", "encode", "decode", "traverse", "save_checkpoint", "load_checkpoint",
           "collapsed_latents", "mutual_information_matrix", "choose_latents", "by_hand",
           "CHECKPOINT_FORMAT", "IMAGE_SIZE"]

#: Tag stored in every checkpoint, checked on load.
CHECKPOINT_FORMAT = "attainment_lite.vae.BetaVAE/1"  # a format identifier, not a module path: kept
#: Side of the square input images in pixels (five stride-2 layers: 64 → 2).
IMAGE_SIZE = 64
_CHANNELS = (32, 32, 64, 64, 128)  # encoder widths, 64→32→16→8→4→2 pixels


def _block(conv: nn.Module, out_ch: int, dropout: float) -> list[nn.Module]:
    return [conv, nn.BatchNorm2d(out_ch), nn.ReLU(inplace=True), nn.Dropout(dropout)]


class BetaVAE(nn.Module):
    """The paper's Beta-VAE for 64 × 64 RGB images.

    Parameters
    ----------
    latent_dim : int, default 32
        Dimension of the Gaussian posterior.
    beta : float, default 20
        Weight of the KL term (β = 1 is the plain VAE).
    dropout : float, default 0.5
        Dropout rate in encoder and decoder.
    dropout_layers : {"all", "ends"}, default "all"
        Where the dropout sits: after every hidden convolutional layer, or only
        after the encoder's last and the decoder's first (next to the latent code).
        The paper's layout is "all"; "ends" is the lighter variant for comparison.
    recon : {"bernoulli", "gaussian"}, default "bernoulli"
        Reconstruction likelihood on [0, 1] pixels: Bernoulli (binary cross-entropy
        on logits) or unit-variance Gaussian (half the squared error).  Both are
        summed over pixels and averaged over images, the KL summed over latents.
    """

    def __init__(self, latent_dim: int = 32, beta: float = 20.0, dropout: float = 0.5,
                 recon: str = "bernoulli", dropout_layers: str = "all"):
        super().__init__()
        check_positive_int(latent_dim, "latent_dim")
        check_real(beta, "beta", low=0.0)
        check_real(dropout, "dropout", low=0.0, high=1.0, high_open=True)
        if recon not in ("bernoulli", "gaussian"):
            raise ValueError(f"recon must be 'bernoulli' or 'gaussian'; got {recon!r}")
        if dropout_layers not in ("all", "ends"):
            raise ValueError(f"dropout_layers must be 'all' or 'ends'; got {dropout_layers!r}")
        self.latent_dim, self.beta, self.dropout, self.recon = int(latent_dim), float(beta), float(dropout), recon
        self.dropout_layers = dropout_layers
        last = len(_CHANNELS) - 1
        # every block keeps its Dropout module (p = 0 where off), so both layouts share state-dict keys
        p_enc = [dropout if dropout_layers == "all" or i == last else 0.0 for i in range(len(_CHANNELS))]
        p_dec = [dropout if dropout_layers == "all" or i == 0 else 0.0 for i in range(last)]
        enc: list[nn.Module] = []
        c_in = 3
        for c, p in zip(_CHANNELS, p_enc):
            enc += _block(nn.Conv2d(c_in, c, 4, stride=2, padding=1), c, p)
            c_in = c
        self.encoder = nn.Sequential(*enc, nn.Flatten())
        flat = _CHANNELS[-1] * 2 * 2
        self.to_stats = nn.Linear(flat, 2 * self.latent_dim)
        self.from_z = nn.Linear(self.latent_dim, flat)
        dec: list[nn.Module] = []
        rev = list(_CHANNELS[::-1])  # 128, 64, 64, 32, 32
        for c_a, c_b, p in zip(rev[:-1], rev[1:], p_dec):
            dec += _block(nn.ConvTranspose2d(c_a, c_b, 4, stride=2, padding=1), c_b, p)
        dec.append(nn.ConvTranspose2d(rev[-1], 3, 4, stride=2, padding=1))  # 32 → 64, pixel logits
        self.decoder = nn.Sequential(*dec)

    def config(self) -> dict:
        """Constructor arguments, as stored in a checkpoint."""
        return {"latent_dim": self.latent_dim, "beta": self.beta, "dropout": self.dropout, "recon": self.recon,
                "dropout_layers": self.dropout_layers}

    def encode_stats(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Posterior mean and log-variance for a batch (N, 3, 64, 64) in [0, 1]."""
        mu, logvar = self.to_stats(self.encoder(x)).chunk(2, dim=1)
        return mu, logvar.clamp(-30.0, 20.0)

    def decode_logits(self, z: torch.Tensor) -> torch.Tensor:
        """Pixel logits (N, 3, 64, 64) of a batch of latents."""
        return self.decoder(self.from_z(z).view(-1, _CHANNELS[-1], 2, 2))

    def forward(self, x: torch.Tensor):
        mu, logvar = self.encode_stats(x)
        z = mu + torch.randn_like(mu) * torch.exp(0.5 * logvar) if self.training else mu
        return self.decode_logits(z), mu, logvar

    def loss_terms(self, x: torch.Tensor, beta: float | None = None
                   ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(loss, recon, kl) per image averaged over the batch; loss = recon + β·KL.

        ``beta`` overrides the model's β for this batch (the KL warm-up of training).
        """
        logits, mu, logvar = self(x)
        if self.recon == "bernoulli":
            rec = F.binary_cross_entropy_with_logits(logits, x, reduction="none")
        else:
            rec = 0.5 * (torch.sigmoid(logits) - x) ** 2
        rec = rec.flatten(1).sum(1).mean()
        kl = (0.5 * (mu.pow(2) + logvar.exp() - 1.0 - logvar)).sum(1).mean()
        return rec + (self.beta if beta is None else float(beta)) * kl, rec, kl


# ---------------------------------------------------------------------------------------------
# data conversion


def _as_uint8_or_unit(images, name: str = "images") -> np.ndarray:
    a = np.asarray(images)
    if a.ndim == 3:
        a = a[None]
    if a.ndim != 4 or a.shape[1:] != (IMAGE_SIZE, IMAGE_SIZE, 3):
        raise ValueError(f"{name} must have shape (n, {IMAGE_SIZE}, {IMAGE_SIZE}, 3); got {a.shape}")
    if a.dtype == np.uint8:
        return a
    if np.issubdtype(a.dtype, np.floating):
        if not np.all(np.isfinite(a)) or a.min() < 0.0 or a.max() > 1.0:
            raise ValueError(f"float {name} must lie in [0, 1] (uint8 for 0..255)")
        return a.astype(np.float32)
    raise ValueError(f"{name} must be uint8 (0..255) or float in [0, 1]; got dtype {a.dtype}")


def _to_tensor(batch: torch.Tensor) -> torch.Tensor:
    """(N, H, W, 3) uint8 or float → (N, 3, H, W) float in [0, 1]."""
    x = batch.permute(0, 3, 1, 2)
    return x.float().div_(255.0) if x.dtype == torch.uint8 else x.float()


def _device(device) -> torch.device:
    if device is None:
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


def _model_device(model: nn.Module) -> torch.device:
    return next(model.parameters()).device


# ---------------------------------------------------------------------------------------------
# training and inference


def train_vae(images, *, epochs: int, batch_size: int = 64, lr: float = 1e-3, seed: int,
              latent_dim: int = 32, beta: float = 20.0, dropout: float = 0.5, recon: str = "bernoulli",
              dropout_layers: str = "all", device=None, progress: bool = True, model: BetaVAE | None = None,
              max_seconds: float | None = None, beta_warmup_epochs: int = 0,
              on_epoch_end=None) -> tuple[BetaVAE, pd.DataFrame]:
    """Train a :class:`BetaVAE` with Adam on ``images``; seeded and reproducible on one device.

    Parameters
    ----------
    images : array (n, 64, 64, 3)
        uint8 or float in [0, 1].
    epochs : int
        Passes over the data.
    batch_size, lr : int, float
        Minibatch size and Adam's learning rate.
    seed : int
        Seeds the weights, the reparameterisation noise, dropout and the shuffle.
    latent_dim, beta, dropout, recon, dropout_layers
        Passed to :class:`BetaVAE` (ignored when ``model`` is given).
    device : str or torch.device, optional
        ``None`` picks CUDA when available, else CPU.
    progress : bool
        Show a tqdm bar over epochs.
    model : BetaVAE, optional
        Continue training this model instead of a fresh one.
    max_seconds : float, optional
        Stop after the epoch during which this much wall time has passed.
    beta_warmup_epochs : int, default 0
        KL warm-up (Bowman et al. 2016): the KL weight rises linearly from β/W in
        the first epoch to the model's β at epoch W = ``beta_warmup_epochs`` and
        stays there.  Small image details (the ice sheet) are learnt while the KL
        pressure is low and kept afterwards only if they pay for their KL; without
        warm-up a large β can close every latent but the dominant ones before the
        details are found.  0 trains at β throughout.
    on_epoch_end : callable, optional
        Called as ``on_epoch_end(epoch, model, row)`` after each epoch with the model
        in eval mode (for checkpoints or held-out scores during long runs).

    Returns
    -------
    model : BetaVAE
        In eval mode.
    history : pandas.DataFrame
        One row per epoch: ``epoch``, ``beta`` (the KL weight used), ``loss``,
        ``recon``, ``kl`` (means over the epoch's batches, per image) and
        ``seconds`` (cumulative).
    """
    check_positive_int(epochs, "epochs")
    check_positive_int(batch_size, "batch_size", minimum=2, why="batch norm needs 2 images")
    if not (isinstance(lr, (int, float)) and lr > 0):
        raise ValueError(f"lr must be a positive number; got {lr!r}")
    if isinstance(beta_warmup_epochs, bool) or not isinstance(beta_warmup_epochs, (int, np.integer)) \
            or beta_warmup_epochs < 0:
        raise ValueError(f"beta_warmup_epochs must be an integer >= 0; got {beta_warmup_epochs!r}")
    if on_epoch_end is not None and not callable(on_epoch_end):
        raise ValueError(f"on_epoch_end must be callable; got {type(on_epoch_end).__name__}")
    data = _as_uint8_or_unit(images)
    if len(data) < 2:
        raise ValueError(f"images must hold at least 2 images (batch norm); got {len(data)}")
    dev = _device(device)
    torch.manual_seed(seed)
    if model is None:
        model = BetaVAE(latent_dim=latent_dim, beta=beta, dropout=dropout, recon=recon,
                        dropout_layers=dropout_layers)
    model = model.to(dev)
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    gen = torch.Generator().manual_seed(int(seed))
    ds = torch.utils.data.TensorDataset(torch.from_numpy(np.ascontiguousarray(data)))
    # drop a last batch of one image: batch norm cannot normalise it
    drop_last = len(data) % batch_size == 1
    loader = torch.utils.data.DataLoader(ds, batch_size=int(batch_size), shuffle=True, generator=gen,
                                         drop_last=drop_last)
    rows = []
    t0 = time.perf_counter()
    bar = range(1, int(epochs) + 1)
    if progress:
        bar = tqdm(bar, desc="Beta-VAE", unit="epoch")
    model.train()
    for epoch in bar:
        beta_now = model.beta * min(1.0, epoch / beta_warmup_epochs) if beta_warmup_epochs else model.beta
        sums = np.zeros(3)
        count = 0
        for (batch,) in loader:
            x = _to_tensor(batch.to(dev, non_blocking=True))
            loss, rec, kl = model.loss_terms(x, beta=beta_now)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sums += len(x) * np.array([loss.item(), rec.item(), kl.item()])
            count += len(x)
        loss_m, rec_m, kl_m = sums / count
        rows.append({"epoch": epoch, "beta": beta_now, "loss": loss_m, "recon": rec_m, "kl": kl_m,
                     "seconds": time.perf_counter() - t0})
        if progress:
            bar.set_postfix(beta=f"{beta_now:.3g}", loss=f"{loss_m:.1f}", recon=f"{rec_m:.1f}", kl=f"{kl_m:.2f}")
        if on_epoch_end is not None:
            model.eval()
            on_epoch_end(epoch, model, dict(rows[-1]))
            model.train()
        if max_seconds is not None and time.perf_counter() - t0 >= max_seconds:
            break
    model.eval()
    return model, pd.DataFrame(rows, columns=["epoch", "beta", "loss", "recon", "kl", "seconds"])


#: Below this many images, :func:`encode` runs on one thread.
SMALL_BATCH = 16


@torch.no_grad()
def encode(model: BetaVAE, images, batch_size: int = 256, *, return_logvar: bool = False):
    """Posterior means (n, latent_dim) of ``images``, in eval mode (deterministic).

    With ``return_logvar=True`` also the posterior log-variances. A batch of fewer than
    :data:`SMALL_BATCH` images is encoded on one thread: waking the other threads costs
    more than their share of so little work (on a busy two-core machine, 5 ms against
    about 100 ms for one image).
    """
    data = _as_uint8_or_unit(images)
    model.eval()
    dev = _model_device(model)
    mus, lvs = [], []
    threads = torch.get_num_threads()
    if len(data) < SMALL_BATCH:
        torch.set_num_threads(1)
    try:
        for i in range(0, len(data), int(batch_size)):
            x = _to_tensor(torch.from_numpy(np.ascontiguousarray(data[i:i + batch_size])).to(dev))
            mu, lv = model.encode_stats(x)
            mus.append(mu.cpu().numpy())
            lvs.append(lv.cpu().numpy())
    finally:
        torch.set_num_threads(threads)
    mu = np.concatenate(mus).astype(np.float64)
    return (mu, np.concatenate(lvs).astype(np.float64)) if return_logvar else mu


@torch.no_grad()
def decode(model: BetaVAE, z) -> np.ndarray:
    """Images (n, 64, 64, 3), float in [0, 1], decoded from latents ``z`` (n, latent_dim)."""
    z = np.atleast_2d(np.asarray(z, dtype=np.float32))
    if z.shape[1] != model.latent_dim:
        raise ValueError(f"z must have {model.latent_dim} columns (latent_dim); got shape {z.shape}")
    model.eval()
    logits = model.decode_logits(torch.from_numpy(z).to(_model_device(model)))
    return torch.sigmoid(logits).permute(0, 2, 3, 1).cpu().numpy()


def traverse(model: BetaVAE, image, latent_indices, values) -> np.ndarray:
    """Latent traversal: decode ``image``'s posterior mean with one latent set to each value.

    Returns
    -------
    numpy.ndarray
        Shape (len(latent_indices), len(values), 64, 64, 3), float in [0, 1]; row i
        varies latent ``latent_indices[i]`` over ``values`` with the others fixed.
    """
    mu = encode(model, image)[0]
    idx = [check_latent_index(i, model.latent_dim, "each of latent_indices")
           for i in np.atleast_1d(latent_indices)]
    vals = np.asarray(values, dtype=float).ravel()
    zs = np.repeat(mu[None, None, :], len(idx) * len(vals), axis=0).reshape(len(idx), len(vals), -1).copy()
    for r, i in enumerate(idx):
        zs[r, :, i] = vals
    return decode(model, zs.reshape(-1, model.latent_dim)).reshape(len(idx), len(vals), IMAGE_SIZE,
                                                                    IMAGE_SIZE, 3)


# ---------------------------------------------------------------------------------------------
# checkpoints


def _plain(value, where: str = "meta"):
    """Check that ``value`` holds only what ``torch.load(weights_only=True)`` reads back."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, (np.integer, np.floating, np.bool_)):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise ValueError(f"{where} keys must be strings; got {k!r}")
            out[k] = _plain(v, f"{where}[{k!r}]")
        return out
    raise ValueError(f"{where} must hold only None, bool, numbers, strings, lists and dicts; "
                     f"got {type(value).__name__}")


def save_checkpoint(model: BetaVAE, path: str | os.PathLike, *, meta: dict | None = None) -> Path:
    """Write ``model``'s weights, constructor arguments and ``meta`` (plain data) with ``torch.save``."""
    if not isinstance(model, BetaVAE):
        raise ValueError(f"model must be a BetaVAE; got {type(model).__name__}")
    path = Path(path)
    state = {k: v.detach().cpu() for k, v in model.state_dict().items()}
    blob = {"format": CHECKPOINT_FORMAT, "config": model.config(), "state_dict": state,
            "meta": _plain(dict(meta or {}))}
    with atomic_write(path, "wb") as fh:
        torch.save(blob, fh)
    return path


def _read_checked(path: Path, require_sidecar: bool) -> bytes:
    """The bytes of ``path``, checked against the SHA-256 of its sidecar where it has one.

    The bytes hashed are the bytes then loaded, so the file cannot change between check and load.
    """
    has_sidecar = provenance_path(path).exists()
    if require_sidecar and not has_sidecar:
        raise FileNotFoundError(f"no provenance sidecar {provenance_path(path).name} beside {path}")
    record = read_sidecar(path) if has_sidecar else None
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ValueError(f"{path} is not a readable checkpoint ({type(exc).__name__}: {exc})") from exc
    if record is not None:
        check_digest(path, hashlib.sha256(data).hexdigest(), record)
    return data


def _check_state_dict(path: Path, state, reference: dict, cfg: dict, expected: str) -> None:
    """Keys, types and shapes exactly those of ``reference`` (a fresh model's), and finite weights."""
    if not isinstance(state, dict):
        raise ValueError(f"{path} has a state_dict of type {type(state).__name__}, not a dict; {expected}")
    missing = [k for k in reference if k not in state]
    unexpected = sorted((k for k in state if k not in reference), key=str)
    if missing or unexpected:
        parts = ([f"missing key(s) {missing}"] if missing else []) + (
            [f"unexpected key(s) {unexpected}"] if unexpected else [])
        raise ValueError(f"{path} does not fit the BetaVAE architecture of config {cfg}: {'; '.join(parts)}; "
                         f"{expected}")
    for key, ref in reference.items():
        value = state[key]
        if not isinstance(value, torch.Tensor):
            raise ValueError(f"{path} does not fit the BetaVAE architecture: {key} is a {type(value).__name__}, "
                             f"not a tensor; {expected}")
        if tuple(value.shape) != tuple(ref.shape):
            raise ValueError(f"{path} does not fit the BetaVAE architecture of config {cfg}: {key} has shape "
                             f"{tuple(value.shape)}, expected {tuple(ref.shape)}; {expected}")
        if value.is_floating_point() != ref.is_floating_point() or value.is_complex():
            raise ValueError(f"{path} does not fit the BetaVAE architecture: {key} has dtype {value.dtype}, "
                             f"expected {ref.dtype}; {expected}")
    for key, value in state.items():
        if value.is_floating_point():
            bad = ~torch.isfinite(value)
            if bad.any():
                word = "NaN" if torch.isnan(value).any() else "inf"
                raise ValueError(f"{path}: weights must be finite; {key} holds {word} "
                                 f"({int(bad.sum())} of {value.numel()} values); the training diverged or the "
                                 f"file was damaged")


def load_checkpoint(path: str | os.PathLike, *, device=None, require_sidecar: bool = False
                    ) -> tuple[BetaVAE, dict]:
    """Read a checkpoint written by :func:`save_checkpoint`, checked; the model is in eval mode.

    The checks, in order:

    1. If a provenance sidecar ``<path>.provenance.json`` exists beside the file
       (:func:`attainment_lite.runs.provenance.provenance_path`), the file's SHA-256 must be
       the one it records; the bytes hashed are the bytes loaded.  With
       ``require_sidecar=True`` the sidecar must exist.
    2. The file holds the dict :func:`save_checkpoint` writes: its format tag, a
       config :class:`BetaVAE` accepts, a state dict whose every value is a tensor
       with exactly the keys and shapes of ``BetaVAE(**config)``, and a ``meta``
       that is a dict of plain data (None, bool, numbers, strings, lists, dicts).
    3. Every floating tensor (weights and batch-norm statistics) is finite.

    Only the sidecar catches a changed byte inside the weights: torch's zip records
    carry CRC-32 checksums, but ``torch.load`` does not check them (measured with
    torch 2.13), so without a sidecar a flipped byte in a weight loads silently as an
    altered -- usually still finite -- weight.

    Parameters
    ----------
    path : path-like
        The checkpoint.
    device : str or torch.device, optional
        Where to put the model; CPU by default.
    require_sidecar : bool, default False
        Refuse a checkpoint that has no provenance sidecar (as
        :func:`attainment_lite.features.pretrained.load_pretrained` does for the committed model).

    Returns
    -------
    model : BetaVAE
        In eval mode.
    meta : dict
        The checkpoint's ``meta``, a fresh copy.

    Raises
    ------
    ValueError
        Naming the file: if the file is not such a checkpoint (unreadable bytes, a
        foreign pickle, a state dict of another architecture, missing keys, a non-dict
        meta), if a weight is NaN or infinite (naming the first such tensor), or if the
        file's SHA-256 differs from its sidecar's (it changed after it was made).
        Naming the sidecar: if the sidecar is not a JSON object with a SHA-256 digest.
    FileNotFoundError
        If there is no file at ``path``, or ``require_sidecar`` and no sidecar beside it.
    """
    path = Path(path)
    expected = f"expected a Beta-VAE checkpoint written by save_checkpoint (format {CHECKPOINT_FORMAT!r})"
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint file at {path}")
    data = _read_checked(path, require_sidecar)
    try:
        blob = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, OSError, ValueError, TypeError,
            AttributeError, ImportError, KeyError, IndexError) as exc:
        raise ValueError(f"{path} is not a readable checkpoint ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else ''}); {expected}") from exc
    if not isinstance(blob, dict):
        raise ValueError(f"{path} holds a {type(blob).__name__}, not a checkpoint dict; {expected}")
    missing = [k for k in ("format", "config", "state_dict", "meta") if k not in blob]
    if missing:
        raise ValueError(f"{path} lacks the key(s) {missing}; {expected}")
    if blob["format"] != CHECKPOINT_FORMAT:
        raise ValueError(f"{path} has format {blob['format']!r}; {expected}")
    cfg = blob["config"]
    keys = {"latent_dim", "beta", "dropout", "recon", "dropout_layers"}
    if not isinstance(cfg, dict) or set(cfg) != keys:
        raise ValueError(f"{path} has config {cfg!r}; {expected} with {', '.join(sorted(keys))}")
    meta = blob["meta"]
    if not isinstance(meta, dict):
        raise ValueError(f"{path}: meta must be a dict of plain data (None, bool, numbers, strings, lists and "
                         f"dicts); got {type(meta).__name__}; {expected}")
    try:
        meta = _plain(meta)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}; {expected}") from exc
    try:
        model = BetaVAE(**cfg)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{path} has a config BetaVAE refuses ({exc}); {expected}") from exc
    _check_state_dict(path, blob["state_dict"], model.state_dict(), cfg, expected)
    try:
        model.load_state_dict(blob["state_dict"], strict=True)
    except (RuntimeError, ValueError, TypeError, AttributeError) as exc:
        raise ValueError(f"{path} does not fit the BetaVAE architecture ({str(exc).splitlines()[0]}); "
                         f"{expected}") from exc
    model.eval()
    return model.to(_device(device) if device is not None else torch.device("cpu")), meta


# ---------------------------------------------------------------------------------------------
# latent choice


def _check_z(z, name: str = "z") -> np.ndarray:
    z = np.asarray(z, dtype=float)
    if z.ndim != 2 or len(z) < 2:
        raise ValueError(f"{name} must be a 2-D array (n images, latent_dim) with n >= 2; got shape {z.shape}")
    if not np.all(np.isfinite(z)):
        raise ValueError(f"{name} must be finite")
    return z


def collapsed_latents(z, threshold: float = 0.01, logvar=None) -> np.ndarray:
    """Indices of latents that carry no information: posterior-mean variance below ``threshold``.

    A collapsed latent has its posterior at the prior for every image (KL ≈ 0), so its
    mean is ≈ 0 whatever the image; an active one spreads its means over ≈ unit
    variance.  With ``logvar`` also the latents whose mean posterior variance is ≈ 1
    (> 1 − threshold), i.e. per-latent KL ≈ 0.
    """
    z = _check_z(z)
    dead = z.var(axis=0) < threshold
    if logvar is not None:
        lv = np.asarray(logvar, dtype=float)
        if lv.shape != z.shape:
            raise ValueError(f"logvar must have the shape of z {z.shape}; got {lv.shape}")
        kl = 0.5 * (z ** 2 + np.exp(lv) - 1.0 - lv).mean(axis=0)
        dead |= kl < threshold
    return np.flatnonzero(dead)


def _is_discrete(y: np.ndarray, max_classes: int = 10) -> bool:
    return (np.issubdtype(y.dtype, np.integer) or np.issubdtype(y.dtype, np.bool_)
            or (np.all(y == np.round(y)) and len(np.unique(y)) <= max_classes))


def _entropy_nats(y: np.ndarray) -> float:
    _, counts = np.unique(y, return_counts=True)
    p = counts / counts.sum()
    return float(-(p * np.log(p)).sum())


def mutual_information_matrix(z, factors: pd.DataFrame, *, seed: int = 0, normalise: bool = True,
                              max_samples: int = 4000, n_neighbors: int = 3, n_bins: int = 20) -> pd.DataFrame:
    """Mutual information between each latent (rows) and each factor (columns).

    As in the MIG score (Chen et al. 2018), each factor is discrete: a continuous
    factor (e.g. ``angle_deg``) is cut into ``n_bins`` equal-count bins, a discrete
    one (integer, bool, or ≤ 10 whole-number values, e.g. ``ice``) is kept.  The MI
    of each latent's posterior mean with it is estimated by nearest neighbours
    (``sklearn.feature_selection.mutual_info_classif``) and, with
    ``normalise=True``, divided by the factor's entropy, so it lies in [0, 1]:
    1 means the latent determines the factor (to the bin).

    Parameters
    ----------
    z : array (n, latent_dim)
        Posterior means.
    factors : DataFrame
        n rows; every column is a factor.
    seed : int
        Seeds the subsample and the estimators' jitter.
    max_samples : int
        Subsample of images used (the estimators are O(n log n) per latent).
    n_bins : int
        Bins of a continuous factor (20 bins of 1.5° for the angle); fewer when
        there are too few images for 4 (n_neighbors + 1) a bin.
    """
    # deferred: scikit-learn estimators cost up to 2 s at import
    from sklearn.feature_selection import mutual_info_classif

    z = _check_z(z)
    if not isinstance(factors, pd.DataFrame) or len(factors) != len(z):
        raise ValueError(f"factors must be a DataFrame with one row per image ({len(z)}); "
                         f"got {type(factors).__name__} of length {len(factors)}")
    if isinstance(n_bins, bool) or not isinstance(n_bins, (int, np.integer)) or n_bins < 2:
        raise ValueError(f"n_bins must be an integer >= 2; got {n_bins!r}")
    idx = np.arange(len(z))
    if len(z) > max_samples:
        idx = np.sort(np.random.default_rng(seed).choice(len(z), max_samples, replace=False))
    zs = z[idx]
    # constant columns (collapsed latents) carry no information; the estimators need spread
    active = zs.std(axis=0) > 1e-12
    out = {}
    for col in factors.columns:
        y = factors[col].to_numpy()[idx]
        if not np.all(np.isfinite(y.astype(float))):
            raise ValueError(f"factor {col!r} must be finite")
        if _is_discrete(y):
            labels = y.astype(int)
        else:
            # at least 4 (n_neighbors + 1) images a bin, or the estimator has no neighbours to count
            bins = max(2, min(int(n_bins), len(y) // (4 * (n_neighbors + 1))))
            edges = np.quantile(y.astype(float), np.linspace(0, 1, bins + 1)[1:-1])
            labels = np.searchsorted(edges, y.astype(float), side="right")
        mi = np.zeros(z.shape[1])
        if active.any() and len(np.unique(labels)) > 1:
            mi[active] = mutual_info_classif(zs[:, active], labels, discrete_features=False,
                                             n_neighbors=n_neighbors, random_state=seed)
        if normalise:
            h = _entropy_nats(labels)
            mi = np.clip(mi / h, 0.0, 1.0) if h > 0 else mi * 0.0
        out[col] = np.clip(mi, 0.0, None)
    df = pd.DataFrame(out, index=pd.RangeIndex(z.shape[1], name="latent"))
    df.columns.name = "factor"
    return df


def choose_latents(z, factors: pd.DataFrame, *, min_gap: float = 0.1, min_mi: float = 0.1,
                   seed: int = 0, mi: pd.DataFrame | None = None,
                   collapse_threshold: float = 0.01) -> dict:
    """Pick one latent per factor where one clearly carries the most information.

    For each factor the latents are ranked by normalised mutual information
    (:func:`mutual_information_matrix`); the top latent is chosen when its MI is at
    least ``min_mi`` and exceeds the runner-up's by at least ``min_gap`` (the MIG gap,
    on the normalised scale).  Otherwise the factor maps to ``None``: no latent is
    informative, or the information is spread over several (entangled).  Collapsed
    latents are never chosen.

    Returns
    -------
    dict
        factor name → latent index (int) or ``None``.  The MI behind the choice comes
        from :func:`mutual_information_matrix`; pass it as ``mi`` to reuse one.
    """
    z = _check_z(z)
    if mi is None:
        mi = mutual_information_matrix(z, factors, seed=seed)
    dead = set(collapsed_latents(z, collapse_threshold).tolist())
    choice = {}
    for col in mi.columns:
        col_mi = mi[col].to_numpy().copy()
        col_mi[list(dead)] = 0.0
        order = np.argsort(col_mi)[::-1]
        top = col_mi[order[0]]
        second = col_mi[order[1]] if len(order) > 1 else 0.0
        choice[col] = int(order[0]) if top >= min_mi and top - second >= min_gap else None
    return choice


def by_hand(latent_dim: int = 32, **indices) -> dict:
    """A by-hand choice, e.g. ``by_hand(ice=3, angle_deg=17)``; indices are checked."""
    out = {}
    for factor, i in indices.items():
        if i is None:
            out[factor] = None
            continue
        out[factor] = check_latent_index(i, latent_dim, f"the latent for {factor!r}")
    return out
