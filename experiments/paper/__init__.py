"""The paper reproduction: ``python -m experiments.reproduce_paper`` (``reproduce``), its report
(``report``), figures (``figures``), video (``video``) and the Bees tuning step (``tuning``)."""
