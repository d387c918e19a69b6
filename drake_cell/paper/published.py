"""The paper's published numbers (Boscariol & Richiedei 2019), in one place: what the study is compared with."""

# (energy J, cycle time s) of each free-cycle-time optimum, Sections 3.1 (Fig. 2) and 3.2 (Fig. 7).
PAPER_OPTIMA = {
    ("regen", "robot_only"): (20.5, 3.23),
    ("regen", "redundant"): (13.6, 2.25),
    ("non_regen", "robot_only"): (25.9, 3.700),
    ("non_regen", "redundant"): (16.9, 2.442),
}
