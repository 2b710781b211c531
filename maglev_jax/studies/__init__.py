"""Studies built from many runs: speed sweeps, Monte Carlo roughness studies and
suspension optimisation (MODEL.md section 7), over a shared resumable chunk store."""
