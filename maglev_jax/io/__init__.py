"""Input and output: the parameter file (:mod:`.config`), atomic result files
(:mod:`.files`), run summaries (:mod:`.summary`) and generic plots (:mod:`.plots`)."""
