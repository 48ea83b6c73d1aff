"""Running an experiment's runs as Ray tasks (optional extra ``snakewarp[ray]``).

Each task opens a batch of runs and advances them together to their ends, writing to their own
run directories. A task that dies is retried by Ray and picks up from the runs' checkpoints, so
retries lose nothing and change nothing: results are identical to the local backend's.
"""

from __future__ import annotations

from collections.abc import Sequence

from snakewarp.experiment import RunSpec, run_local


def _run_batch(specs: Sequence[RunSpec]) -> list[tuple[str, float]]:
    run_local(specs)
    from snakewarp.rundir import read_json

    return [(s.path, read_json(f"{s.path}/checkpoint.json")["best_fitness"]) for s in specs]


def run_ray(specs: Sequence[RunSpec], address: str | None = None, batch_size: int = 1,
            num_cpus: int | None = None, max_retries: int = 3,
            on_done=None) -> list[tuple[str, float]]:
    """Run ``specs`` as Ray tasks of ``batch_size`` runs; returns (run dir, best fitness) pairs.

    ``address`` joins an existing cluster (``auto`` or ``ray://host:port``); None starts a local
    one with ``num_cpus``. A task asks for one GPU when its runs' device is CUDA.
    """
    try:
        import ray
    except ImportError as e:
        raise ImportError("the ray backend needs Ray: pip install 'snakewarp[ray]'") from e
    if not ray.is_initialized():
        ray.init(address=address, num_cpus=num_cpus, include_dashboard=False,
                 log_to_driver=False, ignore_reinit_error=True)
    task = ray.remote(max_retries=max_retries, retry_exceptions=False)(_run_batch)
    batches = [list(specs[i:i + batch_size]) for i in range(0, len(specs), batch_size)]
    pending = {}
    for batch in batches:
        gpus = 1 if batch[0].cfg.device.startswith("cuda") else 0
        opts = {"num_gpus": gpus}
        if gpus:  # Ray exposes the granted GPU as the task's only device
            batch = [RunSpec(s.path, s.cfg.model_copy(update={"device": "cuda:0"}),
                             s.grammar_text, s.seeds) for s in batch]
        pending[task.options(**opts).remote(batch)] = batch
    results: list[tuple[str, float]] = []
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            pending.pop(ref)
            done = ray.get(ref)
            results.extend(done)
            if on_done is not None:
                for path, best in done:
                    on_done(path, best)
    return sorted(results)
