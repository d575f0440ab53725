"""The learned track predictor of rl.predictor = "learned" (docs/design.md, "A learned predictor")."""
