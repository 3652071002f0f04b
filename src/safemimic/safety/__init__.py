"""Safety Q-functions (paper Sec. III-B, Appendix A): data, model, training, metrics, checkpoints.

Modules (import them directly; this package imports nothing so that ``import safemimic.safety`` is cheap):

* :mod:`safemimic.safety.dataset` -- HDF5 schema, :class:`SafetyDatasetWriter`, :class:`SafetyDataset`;
* :mod:`safemimic.safety.model` -- :class:`SafetyModelConfig`, :class:`SafetyQFunction`,
  :class:`SafetyEnsemble` (``risks``, ``q_safe``, ``risks_batch``);
* :mod:`safemimic.safety.train` -- :class:`TrainConfig`, :func:`train_ensemble`;
* :mod:`safemimic.safety.metrics` -- AUROC, precision, recall, false-negative rate per mode;
* :mod:`safemimic.safety.checkpoint` -- :func:`save_checkpoint`, :func:`load_checkpoint`;
* :mod:`safemimic.safety.synthetic` -- synthetic wall scenes with known labels (tests, benchmarks);
* :mod:`safemimic.safety.collect`, :mod:`safemimic.safety.training_scenes` -- collection in simulation.

The dataset format is documented in ``docs/safety_dataset.md``.
"""
