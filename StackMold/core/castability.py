"""Castability thresholds (`mold-model/2`, castability.md): the defaults,
in one place. A plan records the values it was made with in
`summary.castability`."""

THRESHOLDS = {
    "min_feature": 1.0,       # mm, narrowest element, prop, sheet piece or island
    "min_batch_ml": 1.0,      # ml, smallest batch that mixes in the right ratio
    "min_inlet": 4.0,         # mm, disc a pour opening must hold
    "vent_spacing": 20.0,     # mm, farthest a covered ceiling point may be from a vent (x2)
    "sheet_density": 0.6,     # g/ml, plywood: liquids denser than this float loose pieces
    "stock_tolerance": 0.05,  # fraction, stock thickness varies by this either way
    "print_clearance": 0.2,   # mm per side, printed parts in the sheets they pass through
    "prop_fit": 0.05,         # mm per side, a prop's clearance in its compartment
}
