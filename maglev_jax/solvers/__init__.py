"""Engines that integrate the coupled model: the adaptive diffrax solver
(:mod:`.adaptive`), the fast fixed-step engine for linear vehicles (:mod:`.fast`), the
frequency-domain response on rigid track (:mod:`.frequency`), the shared options
(:mod:`.options`) and the resolution policy (:mod:`.resolution`)."""
