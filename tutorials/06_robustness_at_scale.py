# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Robustness at scale
#
# **What you will learn.** The paper tests its tracker against one model
# error: all inertias, stiffnesses and dampings of the controller's model
# 10 % smaller than the robot's.  A designer asks a wider question: *over the
# spread of parameters I expect, how often does the loop stay stabilizable,
# away from drive singularities, and within its accuracy and torque limits?*
# Answering it takes hundreds or thousands of closed-loop runs.  This
# notebook sets accuracy and torque limits, runs a 200-run Monte Carlo sweep
# of the paper's model-error family with `sdrectl.montecarlo` on this
# machine, reports how many runs meet the limits, reads the table and the
# plots, and shows how the same code runs on a Dask cluster.
#
# Under the test suite (`SDRECTL_QUICK=1`) it runs a small sweep with short
# horizons; open it in Jupyter for the full one.  Each 10 s run takes about
# 2.4 s of CPU with the `fast` extra (numba) installed, once its kernels are
# compiled (`sdrectl precompile`), and about 4.2 s without it (measured on
# the project's 2-core machine), so the full sweep takes about
# 200 × 2.4 s ≈ 8 min of CPU (14 min without numba), divided by the number
# of cores.

# %%
import os
# Each worker process runs BLAS single-threaded (sdrectl sets it in the
# workers); this process too, for the runs it makes itself.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import tempfile
from functools import partial
import numpy as np
import pandas as pd
from IPython.display import Image, Markdown, display

from sdrectl.montecarlo import draw_samples, montecarlo
from sdrectl.paper.compare import RECOMMENDED
from sdrectl.paper.robustness import (ModelErrorFamily, build_trial,
                                      reduce_run, run_robustness,
                                      sample_family)

QUICK = os.environ.get("SDRECTL_QUICK") == "1"  # set by the test suite: small sweep
N = 6 if QUICK else 200
T_FINAL = 0.3 if QUICK else 10.0
out_dir = tempfile.mkdtemp(prefix="robustness-")

# %% [markdown]
# The requirements a run must meet to count as a success: it finishes with
# every pointwise check passed (stabilizable at every solve, away from drive
# singularities), and it meets an accuracy and a torque limit.

# %%
LIMITS = {
    "max_position_error": 1e-3,      # m, after the 1 s settling window starts
    "final_position_error": 1e-4,    # m, at the end of the run
    "peak_torque": 70.0,             # Nm, the paper's printed start-up peak
}


def meets_limits(table):
    """True for the rows that finished, passed every check, and met LIMITS."""
    met = table.ok & (table.check_failures == 0)
    for column, limit in LIMITS.items():
        met &= table[column] <= limit
    return met

# %% [markdown]
# ## 1. The family
#
# A sample draws six independent uniform factors: three on the controller's
# model (inertias, stiffnesses, dampings), centred on the case's own factor
# (0.9 for the model-error case) and uniform within ±`spread` of it,
# relatively: with `spread = 0.1` each model factor lies in
# 0.9 × (1 ± 0.1) = 0.81–0.99.  Three more scale the initial error of each
# driven joint, uniform in 1 ± `spread` times the paper's initial error.
# The controller under test is the one `sdrectl compare` recommends
# (trajectory feedforward from the *sampled* model, SDRE with integral
# action, sampled-data design, saturation; tutorial 05).  With the paper's
# tracker (`controller='paper'`) and `spread = 0` every sample *is*
# the paper's model-error case.

# %%
family = ModelErrorFamily(case="model-error", spread=0.1, t_final=T_FINAL,
                          controller=RECOMMENDED)
rng = np.random.default_rng(0)
pd.DataFrame([sample_family(family, rng) for _ in range(3)])

# %% [markdown]
# ## 2. The three pieces
#
# The sweep is built like Drake's `MonteCarloSimulation`:
#
# * `build_trial(family, sample)` builds one closed loop from one sample --
#   the paper's plant, RK4 sample-and-hold and reference, with a tracker on
#   the sampled model -- and returns a `Trial` (system, time grid, initial
#   state);
# * `reduce_run(trial, response)` reduces the finished run to its figures;
# * `montecarlo(build, sampler, n=..., seed=..., reduce=...)` is the sweep:
#   it seeds each sample from `(seed, sample_id)` alone, so a row never
#   depends on which worker ran it nor on how many samples there are.
#
# One run, by hand: `draw_samples` gives the samples exactly as the sweep
# draws them, so this is the sweep's sample 0 (seed 0) below.

# %%
sample = draw_samples(partial(sample_family, family), n=1, seed=0)[0]
trial = build_trial(family, sample)
row = reduce_run(trial, trial.run())
{k: f"{v:.3g}" for k, v in row.items() if k.startswith(("final", "peak"))}

# %% [markdown]
# ## 3. The sweep
#
# `run_robustness` calls `montecarlo` with these pieces and writes the
# results.  Without a `client`, the runs go to a local Dask cluster of one
# single-threaded worker process per core, started and closed for the sweep;
# a progress bar counts the runs and gives the ETA.  The finished rows are
# kept in `checkpoint.json` as the sweep runs.

# %%
table, paths = run_robustness(family, n=N, seed=0, out_dir=out_dir)
table.head()

# %% [markdown]
# Every row holds the sample, the run's figures (max and final errors, peak
# and RMS torque, the diagnostics summary, the Riccati solves), whether it
# succeeded, and where and how long it ran.  A run that raises -- a drive
# singularity, or an unstabilizable state under `on_failure='raise'` --
# is a row with `ok == False` and the exception's type and message.

# %%
print(f"{int(table.ok.sum())} of {len(table)} runs finished without an error")
met = meets_limits(table)
print(f"success rate against the limits: {met.mean():.0%} "
      f"({int(met.sum())} of {len(table)} runs)")
for column, limit in LIMITS.items():
    print(f"  {column} <= {limit:g}: {(table[column] <= limit).mean():.0%} of runs, "
          f"worst {table[column].max():.3g}")
by_hand = table.loc[table.sample_id == 0, list(row)].iloc[0]
print("sample 0 of the sweep is the run by hand:",
      bool(np.allclose(by_hand.to_numpy(float), list(row.values()), rtol=1e-9, atol=0)))
table[["final_position_error", "final_error_orientation_deg", "peak_torque",
       "rms_torque", "min_stabilizability_margin", "max_drive_condition"]] \
    .describe(percentiles=[0.05, 0.5, 0.95]).T[["5%", "50%", "95%", "max"]]

# %% [markdown]
# (In the short version the test suite runs, each run lasts 0.3 s and ends
# before the loop has settled, so no run meets the final accuracy limit
# there; the full 10 s runs do.)

# %% [markdown]
# ## 4. The plots
#
# ECDFs of the errors and torques: the fraction of runs below each value,
# so a requirement ("final position error under 1 mm") is read off as a
# probability.

# %%
display(Image(paths["ecdf"]))

# %% [markdown]
# The final position error against each model factor: which parameter error
# matters.  The recommended tracker integrates the joint-angle errors, so a
# wrong model changes its transient but not where it settles.  For contrast,
# a smaller sweep of the paper's tracker, which has no integral action and
# settles where gravity and the model's idea of it balance: there the inertia
# factor (the masses) sets the final error.

# %%
display(Image(paths["scatter"]))
paper_family = ModelErrorFamily(case="model-error", spread=0.1,
                                t_final=T_FINAL, controller="paper")
paper_table, paper_paths = run_robustness(paper_family, n=max(N // 4, 4),
                                          seed=0, out_dir=out_dir + "-paper")
print("final position error, 95th percentile: recommended "
      f"{table.final_position_error.quantile(0.95):.2e} m, paper's tracker "
      f"{paper_table.final_position_error.quantile(0.95):.2e} m")
print("success rate against the limits: recommended "
      f"{meets_limits(table).mean():.0%}, paper's tracker "
      f"{meets_limits(paper_table).mean():.0%}")
display(Image(paper_paths["scatter"]))

# %% [markdown]
# The worst run, simulated again here for its time history (the runs are
# deterministic, so the rerun reproduces its row exactly).

# %%
display(Image(paths["worst_run"]))
display(Markdown(open(paths["summary"]).read().split("## Percentiles")[0]))

# %% [markdown]
# ## 5. Interrupted? Resume
#
# Stop a sweep with Ctrl-C (or lose the scheduler): the finished rows are in
# `checkpoint.json`.  Running the same sweep with `resume=True`
# (`sdrectl robustness --resume`) runs only the missing samples.  Here the
# sweep is complete, so resuming reruns nothing:

# %%
again, _ = run_robustness(family, n=N, seed=0, out_dir=out_dir, resume=True,
                          plots=False, progress=False)
bool(again.equals(table))

# %% [markdown]
# ## 6. The same code on a cluster
#
# On a cluster, start one scheduler and as many workers as you have
# machines; one single-threaded worker process per core suits these runs:
#
# ```bash
# dask scheduler                                   # on the scheduler host: tcp://host:8786
# dask worker tcp://host:8786 --nworkers auto --nthreads 1   # on every worker machine
# ```
#
# Every worker needs the same sdrectl (and numpy, python-control) as your
# session.  Then pass the address, in Python or on the command line:
#
# ```python
# table, paths = run_robustness(family, n=2000, seed=0, out_dir="robustness",
#                               client="tcp://host:8786")
# ```
#
# ```bash
# sdrectl robustness --n 2000 --scheduler tcp://host:8786 --out robustness
# ```
#
# The rows are the same, bit for bit, as on one machine: each sample's seed
# comes from the sweep's seed and the sample's number.  Here a second local
# cluster stands in for a remote one, reached by its address:

# %%
from distributed import LocalCluster

with LocalCluster(n_workers=2, threads_per_worker=1,
                  dashboard_address=":0") as cluster:
    remote = montecarlo(partial(build_trial, family),
                        partial(sample_family, family), n=3, seed=0,
                        reduce=reduce_run, client=cluster.scheduler_address,
                        progress=False)
results = [c for c in table.columns if c not in ("wall_time", "cpu_time", "worker")]
print("workers:", sorted(remote.worker.unique()))
print("identical to the local sweep's first rows:",
      remote[results].equals(table[results].head(3)))

# %% [markdown]
# ## What to take away
#
# * `sdrectl.montecarlo` is three pieces: a function that builds one loop
#   from a sample, one that reduces a run to figures, and the sweep, which
#   owns seeding, parallelism, failures and the checkpoint.
# * The sweep runs on Dask: a local cluster by default, yours with
#   `client=` / `--scheduler`, with the same rows either way.
# * A failed run is a row; a dead worker's runs are retried; an interrupted
#   sweep resumes.
# * The controller is a parameter of the family (`controller=`), so the
#   same sweep compares trackers.
# * The requirements are yours: `meets_limits` turns the table into a
#   success rate against them.
