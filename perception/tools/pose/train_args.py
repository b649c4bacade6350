"""The arguments of ``courtside train pose`` (`perception.tools.pose.train`)."""

from __future__ import annotations

import argparse

from perception.pose.config import PRIOR_PRESETS

__all__ = ["add_arguments"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    _model_arguments(parser)
    _schedule_arguments(parser)
    _unsup_arguments(parser)
    _augmentation_arguments(parser)
    _unsup_loss_arguments(parser)
    parser.add_argument("--max-samples", type=int, default=0, help="use at most this many training samples (0: all)")
    parser.add_argument("--fresh", action="store_true", help="ignore CKPT.resume")
    parser.add_argument("--json", action="store_true", help="print a JSON summary on stdout")


def _model_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data", nargs="+", required=True, help="training sequence directories (courtside simulate --out)")
    parser.add_argument("--data-weights", type=float, nargs="+", default=None, metavar="W",
                        help="one sampling weight per --data directory: its samples are drawn W times per epoch "
                             "(e.g. 1.5: every sample once and a fixed random half once more; default 1 each)")
    parser.add_argument("--val", nargs="*", default=[], help="validation directories (reported only)")
    parser.add_argument("--out", required=True, help="checkpoint to write (CKPT.resume holds the resume state)")
    parser.add_argument("--mode", default="sup", choices=["sup", "unsup"], help="supervised or unsupervised (default sup)")
    parser.add_argument("--init", default=None, help="start from this checkpoint (its network shape wins)")
    parser.add_argument("--variant", default="full", choices=["full", "fast"], help="network variant (default full)")
    parser.add_argument("--input", default="both", choices=["points", "heatmaps", "both"], help="input mode")
    parser.add_argument("--resolution", type=int, default=None, help="voxels per cube edge R")
    parser.add_argument("--channels", type=int, nargs=4, default=None, help="4 encoder widths")
    parser.add_argument("--fusion-channels", type=int, default=None, help="fusion net width (full)")
    parser.add_argument("--beta", type=float, default=None,
                        help="soft-argmax sharpness of a new net (default 100, the paper's; see docs/pose.md)")
    parser.add_argument("--sigma", type=float, default=None,
                        help="2D heatmap sigma of a new net, metres at the player (default 0.06)")
    parser.add_argument("--point-features", default=None, choices=["occupancy", "depth"],
                        help="what a fast net's planes see of the points (default occupancy; with --init of an "
                             "occupancy net, depth starts from its weights, the new channels at zero)")


def _schedule_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--schedule", default="step", choices=["step", "cosine"],
                        help="learning-rate schedule (default step: 30 %% for the last 30 %%)")
    parser.add_argument("--epochs", type=float, default=10.0, help="epochs (default 10)")
    parser.add_argument("--minutes", type=float, default=30.0, help="wall-clock budget (default 30)")
    parser.add_argument("--batch-size", type=int, default=8)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--threads", type=int, default=1, help="torch threads, at most 2 (default 1)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--save-every", type=int, default=100, help="steps between checkpoints")


def _unsup_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--no-entropy", action="store_true", help="unsup ablation: drop the gated L3D term")
    parser.add_argument("--no-prior", action="store_true", help="unsup ablation: drop the prior term")
    parser.add_argument("--entropy-lambda", type=float, default=None,
                        help="unsup: entropy gate lambda (default 6, the paper's, for R = 64)")
    parser.add_argument("--prior-preset", default="text", choices=sorted(PRIOR_PRESETS),
                        help="w2d / l_min: the paper's text (default) or its released code")
    parser.add_argument("--prior-units", default="m", choices=["m", "mm"],
                        help="units of the prior term before its weight (default m; mm is 1000 x stronger)")


def _augmentation_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--view-dropout", type=float, default=0.0,
                        help="augmentation: probability that a sample keeps only min..n-1 of its n views (default 0)")
    parser.add_argument("--min-views", type=int, default=2,
                        help="augmentation: fewest views view dropout keeps, 1 or 2 (default 2)")
    parser.add_argument("--keypoint-noise", type=float, default=0.0,
                        help="augmentation: largest per-sample 2D jitter sigma, in 2D pose heights (default 0)")
    parser.add_argument("--keypoint-outliers", type=float, default=0.0,
                        help="augmentation: largest per-sample rate of 2D joints moved 0.1-0.3 pose heights (default 0)")
    parser.add_argument("--limb-swap", type=float, default=0.0,
                        help="augmentation: probability per detected view of one left/right arm or leg pair "
                             "swapped, confidences kept (default 0)")
    parser.add_argument("--point-noise", type=float, default=0.0,
                        help="augmentation: largest per-sample LiDAR point jitter sigma, m (default 0)")
    parser.add_argument("--joint-dropout", type=float, default=0.0,
                        help="augmentation: probability per 2D joint of going missing (default 0)")


def _unsup_loss_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--l2d-robust", default="none", choices=["none", "huber", "truncated"],
                        help="unsup: form of L2D (default none: the paper's confidence-weighted L1)")
    parser.add_argument("--l2d-delta", type=float, default=0.1,
                        help="unsup: Huber knee / truncation threshold, in person image heights (default 0.1)")
    parser.add_argument("--l2d-view-delta", type=float, default=0.0,
                        help="unsup: drop a view from L2D when its median residual exceeds this (person heights; 0: off)")
    parser.add_argument("--w2d", type=float, default=None,
                        help="unsup: weight of L2D (default: the preset's, 0.02 in the paper's text)")
    parser.add_argument("--teacher", default="last", choices=["last", "ema", "tta"],
                        help="unsup: pseudo 3D labels from the sample's previous prediction (last, the paper's), "
                             "from an EMA (mean) teacher, or (tta) labelled once before training by the source "
                             "model's prediction averaged over 8 mirrored / turned copies of the input")
    parser.add_argument("--label-bone-fit", action="store_true",
                        help="unsup, --teacher tta: fit the labels to each player's median bone lengths (pose.bone_fit)")
    parser.add_argument("--consistency", action="store_true",
                        help="check the 2D poses of training and validation samples with the pose stage's "
                             "multi-view consistency step (pose.consistency) before training, as at run time")
    parser.add_argument("--ema-decay", type=float, default=0.99, help="unsup: EMA teacher decay per step")
    parser.add_argument("--adabn", action="store_true",
                        help="unsup: first re-estimate the BatchNorm statistics on the target data (AdaBN; no labels)")
