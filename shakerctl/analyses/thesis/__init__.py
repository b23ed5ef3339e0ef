"""The thesis's tables checked against the model: Table 4 and 7 (:mod:`.tables`), the damping
coefficients of Tables 5-6 (:mod:`.damping`) and the measured strokes and accelerations
(:mod:`.compare`)."""
