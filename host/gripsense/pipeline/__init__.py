"""The pick pipeline: capture, mask, cloud, vacuum decision, grasp network, plan, execute, place.

`run_pick(PickOptions(...))` runs one pick on the bench or in simulation and returns a
`PickResult`; `run_experiment(...)` repeats the paper's 100-pick protocol in simulation.
"""
