"""`dockgrasp tune`: hyperparameter search on Optuna, its trials batched into vmapped programs.

- space.py: the search space in config terms (TOML / JSON file or --param flags)
- objective.py: what a trial is scored by (success, or time / env steps to a target)
- programs.py: K trials as the members of one vmapped program; pruned ones replaced
- study.py: the Optuna study (storage, sampler, pruner, workers) and the trials' lifecycle
- report.py: the trials table, the best config, the plots, the dashboard command
"""
