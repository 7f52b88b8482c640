"""The studies behind the docs pages, one module each: ``python -m experiments.studies.NAME``
(``analytic_twin``, ``contact``, ``controllers``, ``friction``, ``landscape``,
``reading_study``, ``realistic_features``, ``task_optimum``, ``weight_study``, ``wide_weight``).
"""
