"""Where the training jobs of ``python -m sysid.compare`` run: this machine or a Ray cluster.

A job is one stack of models (:func:`sysid.identification.stacked.fit_stacked`). Two
engines run the same job function, so they give the same models:

``local`` (default)
    In this process (``jobs=1``) or a pool of ``jobs`` spawned processes on this machine.
    Workers read the modelling data set from the cache folder and write the trained
    models into it.
``ray``
    Tasks on a Ray cluster (``address``), or on a Ray instance started here with ``jobs``
    CPUs when no address is given. Nothing assumes a shared file system: the modelling
    data set goes once into Ray's object store, each task gets its stack's specs and the
    training settings, and returns the saved model files, which the driver writes into
    its cache (atomically, as the local engine does). Models already in the cache are
    never sent. When connecting to a cluster, the ``sysid`` and ``f16_model`` packages
    travel with the job (Ray ``runtime_env`` ``py_modules``), so the workers run the
    driver's code; the workers need the ``ml`` extra installed (docs/cluster.md).
"""

import shutil
import tempfile
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from ..errors import CompareError

__all__ = ["ENGINES", "LocalEngine", "RayEngine", "make_engine", "train_stack",
           "estimators_for", "save_model"]

#: Engine names accepted by ``--engine``.
ENGINES = ("local", "ray")


def save_model(est, folder):
    """Save a fitted model into the cache entry ``folder`` (through a temporary folder)."""
    tmp = folder.with_name(folder.name + ".partial")
    if tmp.exists():
        shutil.rmtree(tmp)
    est.save(tmp)
    tmp.rename(folder)          # atomic: a cache entry is complete or absent


def estimators_for(specs, data, train_cfg=None):
    """The unfitted regressors of ``specs`` (:class:`~sysid.compare.specs.ModelSpec`)
    and their training frames.

    A spec's own ``train`` settings are used; when ``data`` has a ``seed`` column (the
    data of several seeds, one after the other), a spec trains on the rows of its
    ``seed`` (or of its training settings' seed). ``train_cfg`` is unused and kept for
    the engines' signature.
    """
    from ..identification.families import make

    by_seed = ({k: g for k, g in data.groupby("seed", sort=False)}
               if "seed" in data.columns else None)
    ests, frames = [], []
    for spec in specs:
        cfg = spec.train
        rows = data if by_seed is None else by_seed[
            spec.seed if spec.seed is not None else cfg["seed"]]
        cd = spec.data(rows)
        ests.append(make(spec.feature_set_obj(), cd.target, cfg))
        frames.append(cd.train)
    return ests, frames


def train_stack(specs, data_path, cache_dir, train_cfg=None, progress_desc=None):
    """Train a stack of models into the cache (those not there); returns the count trained.

    Runs in worker processes too (``--jobs``), so it returns nothing heavier than a count.
    ``progress_desc``: show the epochs under this label (single process only).
    """
    import pandas as pd

    from ..identification.stacked import fit_stacked
    from ..progress import Progress

    todo = [s for s in specs if not (Path(cache_dir) / s.key / "model.json").exists()]
    if not todo:
        return 0
    data = pd.read_parquet(data_path)
    ests, frames = estimators_for(todo, data, train_cfg)
    with Progress(max(e.epochs for e in ests), progress_desc or "", unit="epoch",
                  enabled=progress_desc is not None) as bar:
        fit_stacked(ests, frames, progress=bar)
    for spec, est in zip(todo, ests):
        save_model(est, Path(cache_dir) / spec.key)
    return len(todo)


class LocalEngine:
    """Jobs in this process (``jobs=1``) or in ``jobs`` spawned worker processes."""

    name = "local"

    def __init__(self, jobs=1):
        self.jobs = jobs

    def train(self, stacks, data_path, cache_dir, train_cfg, label, show):
        """Train each stack (:func:`train_stack`) into ``cache_dir``."""
        from ..progress import say

        if self.jobs > 1 and len(stacks) > 1:
            with ProcessPoolExecutor(max_workers=self.jobs,
                                     mp_context=get_context("spawn")) as pool:
                futs = [pool.submit(train_stack, st, data_path, cache_dir, train_cfg)
                        for st in stacks]
                for k, (st, f) in enumerate(zip(stacks, futs), start=1):
                    f.result()
                    say(label(k, st) + " trained", show)
        else:
            for k, st in enumerate(stacks, start=1):
                train_stack(st, data_path, cache_dir, train_cfg, label(k, st) if show else None)

    def close(self):
        pass


def _ray():
    try:
        import ray
    except ImportError:
        raise CompareError("--engine ray needs Ray: pip install -e '.[cluster]' (or "
                           "pip install 'ray[tune]').") from None
    return ray


def _remote_train(stack, data, train_cfg):
    """Ray task: train one stack in a scratch folder; return ``{key: {file: bytes}}``."""
    import pandas as pd

    with tempfile.TemporaryDirectory(prefix="sysid_ray_") as tmp:
        tmp = Path(tmp)
        data_path = tmp / "data.parquet"
        (data if isinstance(data, pd.DataFrame) else pd.DataFrame(data)).to_parquet(
            data_path, index=False)
        train_stack(stack, data_path, tmp / "models", train_cfg)
        return {s.key: {f.name: f.read_bytes()
                        for f in sorted((tmp / "models" / s.key).iterdir())}
                for s in stack}


def _write_entry(folder, files):
    tmp = folder.with_name(folder.name + ".partial")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    for name, blob in files.items():
        (tmp / name).write_bytes(blob)
    if folder.exists():                   # another driver finished it meanwhile
        shutil.rmtree(tmp)
        return
    tmp.rename(folder)


class RayEngine:
    """Jobs as Ray tasks, on a cluster (``address``) or a local Ray instance.

    Parameters
    ----------
    address : str, optional
        A running cluster (``ray start --head`` prints it, e.g. ``'10.0.0.5:6379'``, or
        ``'auto'``). Without one, Ray starts here with ``jobs`` CPUs.
    jobs : int
        CPUs of the local instance (ignored with ``address``).
    task_cpus : float
        CPUs each training task reserves.
    """

    name = "ray"

    def __init__(self, address=None, jobs=1, task_cpus=1):
        self.address = address
        self.jobs = jobs
        self.task_cpus = task_cpus
        self._started = False

    def _init(self):
        ray = _ray()
        if ray.is_initialized():
            return ray
        if self.address is None:
            ray.init(num_cpus=self.jobs, include_dashboard=False, log_to_driver=False,
                     configure_logging=False)
        else:
            import f16_model
            import sysid
            ray.init(address=self.address, log_to_driver=False, configure_logging=False,
                     runtime_env={"py_modules": [Path(sysid.__file__).parent,
                                                 Path(f16_model.__file__).parent]})
        self._started = True
        return ray

    def train(self, stacks, data_path, cache_dir, train_cfg, label, show):
        """Send each stack as a task; write the returned models into ``cache_dir``."""
        import pandas as pd

        from ..progress import say

        if not stacks:
            return
        ray = self._init()
        task = ray.remote(num_cpus=self.task_cpus)(_remote_train)
        data_ref = ray.put(pd.read_parquet(data_path))
        refs = [task.remote(st, data_ref, train_cfg) for st in stacks]
        index = {r: k for k, r in enumerate(refs)}
        pending = list(refs)
        done = 0
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            k = index[ready[0]]
            try:
                entries = ray.get(ready[0])
            except ray.exceptions.RayError as err:
                raise CompareError(f"a Ray training task failed ({label(k + 1, stacks[k])}): "
                                   f"{err}") from None
            for key, files in entries.items():
                _write_entry(Path(cache_dir) / key, files)
            done += 1
            say(label(k + 1, stacks[k]) + f" trained on Ray ({done}/{len(stacks)})", show)

    def close(self):
        if self._started:
            _ray().shutdown()
            self._started = False


def make_engine(engine="local", jobs=1, address=None):
    """The engine called ``engine`` (one of :data:`ENGINES`)."""
    if engine == "local":
        if address is not None:
            raise CompareError("--address belongs to --engine ray.")
        return LocalEngine(jobs)
    if engine == "ray":
        _ray()
        return RayEngine(address, jobs)
    raise CompareError(f"unknown engine {engine!r}; valid: {', '.join(ENGINES)}.")
