"""The model: equations only (MODEL.md sections 1-5).

Guideway (:mod:`.guideway`), vehicle (:mod:`.vehicle`), levitation force law
(:mod:`.levitation`), their coupling (:mod:`.coupling`), the irregularity
(:mod:`.irregularity`, :mod:`.spectra`, :mod:`.profiles`) and the paper's
parameter sets (:mod:`.presets`).
"""
