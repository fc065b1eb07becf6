"""The command line of ``python -m sysid.compare``: arguments -> :class:`RunConfig` -> run.

Options left out take the preset's value (or the ``--config`` file's); the command line
and :func:`sysid.compare.run` build the same :class:`~sysid.compare.config.RunConfig`.
"""

import argparse
import shlex
import sys

from f16_model.errors import F16Error

from ..errors import CompareError
from ..flighttest.sensors import SENSOR_PRESETS
from ..identification.datasets import TRAINING_DATA
from .config import FEATURE_CHOICES, HEADLINE_CHOICES, WB_PRESET_NAMES, RunConfig
from .engine import ENGINES

__all__ = ["main", "parser", "config_from_args"]

#: argparse destination -> RunConfig field, where they differ.
_FIELD = {"no_checks": "checks"}


def parser():
    """The argument parser (every option's default is the preset's)."""
    S = argparse.SUPPRESS
    ap = argparse.ArgumentParser(
        prog="python -m sysid.compare", argument_default=S,
        description="Fly the campaign, preprocess it into total coefficients, train the "
                    "Keras models, evaluate them on the validation manoeuvres and write a "
                    "report folder (report.md, report.html, figures/, summary.json). "
                    "Every stage is cached in OUT/cache: re-running trains only what is "
                    "missing.")
    ap.add_argument("comparison", nargs="?", default="all",
                    choices=("features", "envelope", "all", "weight-balance"),
                    help="which comparison to run (default: all); weight-balance runs the "
                         "in-flight weight and balance identification instead")
    ap.add_argument("--config", metavar="FILE.toml",
                    help="a run file: RunConfig fields (preset, seeds, sensors, epochs, "
                         "feature_sets, ...) as TOML keys; options given here win")
    ap.add_argument("--preset", choices=("quick", "thesis", "paper"),
                    help="features/envelope/all: quick (a reduced protocol, about 7 "
                         "minutes on 2 cores from an empty folder) or thesis (the thesis' 128-manoeuvre "
                         "protocol); weight-balance: quick or paper (the paper's protocol) "
                         "(default: quick)")
    ap.add_argument("--out", help="report folder (default: reports/<preset>, or "
                                  "reports/weight_balance_<preset>)")
    ap.add_argument("--seed", type=int, help="seed of sensors and training (0)")
    ap.add_argument("--seeds", type=int, nargs="+", metavar="SEED",
                    help="several seeds (e.g. --seeds 0 1 2): the tables show the mean and "
                         "standard deviation over them; overrides --seed")
    ap.add_argument("--campaign", metavar="FILE.toml",
                    help="fly this campaign file instead of the preset's campaign (the "
                         "layout of sysid.flighttest.campaign.campaign_to_toml; "
                         "campaigns/ has examples)")
    ap.add_argument("--fidelity", choices=("hifi", "lofi"),
                    help="aerodynamic model flown: hifi (NASA TP-1538 tables) or lofi "
                         "(Stevens & Lewis tables) (default: hifi)")
    ap.add_argument("--sensors", choices=sorted(SENSOR_PRESETS),
                    help="sensor preset (default: the preset's: ideal for thesis, as the "
                         "thesis models no sensors; flight_test for quick)")
    ap.add_argument("--jobs", type=int,
                    help="parallel training processes (default: 1; at most the machine's "
                         "cores)")
    ap.add_argument("--engine", choices=ENGINES,
                    help="where the training jobs run: local (this machine, --jobs "
                         "processes) or ray (a Ray cluster, see --address; docs/cluster.md)"
                         " (default: local)")
    ap.add_argument("--address",
                    help="with --engine ray: the cluster's address (ray start --head "
                         "prints it; 'auto' finds a local one); default: start Ray here "
                         "with --jobs CPUs")
    ap.add_argument("--network", metavar="FILE",
                    help="network and optimiser settings (JSON, e.g. the best.json of "
                         "python -m sysid.tune) instead of the thesis' 10 x 128 ReLU")
    ap.add_argument("--epochs", type=int,
                    help="override the preset's epoch limit (e.g. for a smoke test)")
    ap.add_argument("--no-checks", action="store_false", dest="no_checks",
                    help="skip the classical baselines and the proof-of-match simulation "
                         "of the features comparison")
    ap.add_argument("--compat", action="store_true",
                    help="correct the logs by the data compatibility check (sensor biases "
                         "and vane scale factors per flight) before preprocessing")
    ap.add_argument("--beside", metavar="DIR",
                    help="a variant's report folder (e.g. the thesis preset with "
                         "--sensors flight_test) whose feature-set results this report "
                         "tabulates beside its own")
    ap.add_argument("--epochs-from", metavar="DIR",
                    help="train for the epoch counts another run's grouped CV chose (its "
                         "report folder), e.g. a sensor variant of the thesis preset")
    ap.add_argument("--feature-sets", nargs="+", choices=FEATURE_CHOICES,
                    help="feature sets per coefficient (default: the preset's four: the "
                         "thesis' fs1 and fs2, phys, and the stepwise-selected sel; "
                         "struct: a structured network on its excitation terms; "
                         "struct_decay, struct_relu: the same trained at batch 256 with a "
                         "decaying learning rate, with tanh or ReLU)")
    ap.add_argument("--training-data", choices=TRAINING_DATA,
                    help="what each coefficient's models train on: its own manoeuvre "
                         "types (per_type, the thesis') or every training manoeuvre "
                         "(global)")
    ap.add_argument("--headline", action="store_true",
                    help="choose one headline model per coefficient (feature set, family, "
                         "training data) by grouped CV over the training manoeuvres, and "
                         "train it on every seed (thesis preset)")
    ap.add_argument("--headline-choices", nargs="+", metavar="CHOICE[:DATA]",
                    help="the headline's candidates: feature-set choices "
                         f"({', '.join(FEATURE_CHOICES)}), each cross-validated on both "
                         "training data, or on one with ':per_type' or ':global' (default: "
                         f"{' '.join(HEADLINE_CHOICES)})")
    ap.add_argument("--ensemble", type=int, metavar="K",
                    help="with --headline: also train each headline as a deep ensemble of "
                         "K members from independent seeds (mean, spread, coverage)")
    ap.add_argument("--coefficients", nargs="+", metavar="COEF",
                    help="only these coefficients' feature-set models (e.g. CD CL Cm; "
                         "needs --no-checks)")
    ap.add_argument("--quiet", action="store_true", help="no progress output")
    return ap


def config_from_args(args, command=None):
    """The :class:`RunConfig` of parsed arguments (a ``--config`` file, then the
    options given)."""
    given = {_FIELD.get(k, k): v for k, v in vars(args).items()}
    given.pop("comparison", None)
    path = given.pop("config", None)
    given["comparison"] = args.comparison
    if command is not None:
        given["command"] = command
    if path is not None:
        return RunConfig.from_toml(path, **given)
    return RunConfig.from_preset(given.pop("preset", "quick"), **given)


def _weight_balance(args, command):
    given = vars(args)
    if given.get("compat"):
        raise CompareError("--compat belongs to the features/envelope/all "
                           "comparisons: the weight-balance report always shows the "
                           "in-flight estimates from corrected logs beside the "
                           "uncorrected ones.")
    if "seeds" in given or "campaign" in given or "config" in given:
        raise CompareError("--seeds, --campaign and --config belong to the features/"
                           "envelope/all comparisons; weight-balance takes --seed and its "
                           "preset's campaign.")
    preset = given.get("preset", "quick")
    if preset not in WB_PRESET_NAMES:
        raise CompareError(
            f"preset {preset!r} belongs to the features/envelope/all "
            f"comparisons; weight-balance takes {' or '.join(WB_PRESET_NAMES)}.")
    from ..weight_balance.report import run_wb
    run_wb(preset, given.get("out") or f"reports/weight_balance_{preset}",
           given.get("seed", 0), given.get("quiet", False), command=command)


def main(argv=None):
    """``python -m sysid.compare``; returns the exit status (0, or 2 on an error)."""
    args = parser().parse_args(argv)
    command = shlex.join(["python", "-m", "sysid.compare",
                          *(argv if argv is not None else sys.argv[1:])])
    try:
        if args.comparison == "weight-balance":
            _weight_balance(args, command)
            return 0
        from .pipeline import run
        run(config_from_args(args, command))
    except (F16Error, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0
