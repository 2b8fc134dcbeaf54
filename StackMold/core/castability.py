"""Thresholds of the castability rules (`mold-model/2`, castability.md):
the one place their defaults live; plans record the values used
(`summary.castability`)."""

THRESHOLDS = {
    "min_feature": 1.0,       # mm: narrowest part, prop, piece or element
    "min_batch_ml": 1.0,      # ml: smallest batch worth mixing
    "min_inlet": 4.0,         # mm: disc a pour opening must hold
    "vent_spacing": 20.0,     # mm: farthest spacing of vents under a covered ceiling
    "sheet_density": 0.6,     # g/ml: plywood; denser liquids lift loose pieces
    "stock_tolerance": 0.05,  # fraction: stock thickness variation the brackets take up
    "print_clearance": 0.2,   # mm per side around printed parts in the sheets
    "prop_fit": 0.05,         # mm per side: props slide into their compartment
}
