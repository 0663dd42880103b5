"""dsf: distributional successor features, from Python.

The C++ library behind the ``dsf`` command line, with the Gymnasium API:

    import dsf
    env = dsf.make_env("reacher")               # gymnasium.Env, reward wᵀφ
    obs, info = env.reset(seed=0)               # info["phi"] after each step
    mo = dsf.make_env("deep_sea_treasure", multi_objective=True)  # reward φ

    run = dsf.train("configs/dst_sfols.toml", overrides={"seed": 1})
    run = dsf.load_run("runs/deep_sea_treasure__sfols__tabular_sf_neutral__seed0")
    run.metrics["eval/expected_return"]["value"]
    run.library.act(obs, w=[0.5, 0.5])          # (D)GPI over the library
    dsf.transfer(run, w=[0.3, 0.7])             # greedy episodes on a new task

Errors raise dsf.Error subclasses (dsf._errors) with the CLI's messages.
See docs/design.md §12 for how the package is built.
"""

import os as _os

# An installed package carries the MuJoCo models in dsf/share/dsf/models;
# the module and bin/dsf look there unless DSF_MODELS_DIR says otherwise.
_models = _os.path.join(_os.path.dirname(__file__), "share", "dsf", "models")
if _os.path.isdir(_models):
    _os.environ.setdefault("DSF_MODELS_DIR", _models)

from dsf._dsf import __version__, version_text  # noqa: E402
from dsf._errors import (  # noqa: E402
    Error, FailedPrecondition, Internal, InvalidArgument,
    IoError, NotFound)
from dsf.env import DsfEnv, DsfMOEnv, environments, make_env  # noqa: E402
from dsf.run import Library, Run, load_run  # noqa: E402
from dsf.commands import (  # noqa: E402
    Sweep, learners, risks, sweep, train, transfer)

__all__ = [
    "DsfEnv", "DsfMOEnv", "Error", "FailedPrecondition", "Internal",
    "InvalidArgument", "IoError", "Library", "NotFound", "Run", "Sweep",
    "__version__", "environments", "learners", "load_run", "make_env",
    "risks", "sweep", "train", "transfer", "version_text",
]
