"""The trainer: ``python -m prl_rs.train`` (imitation from ORCA, then TD learning)."""
