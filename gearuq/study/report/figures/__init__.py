"""The report's figures: :mod:`.style` (the one style, the registry of saved figures) and :mod:`.study` (the
figures of a study's analysis and samples). With :mod:`gearuq.study.report.paper`, the only matplotlib code of
gearuq."""
