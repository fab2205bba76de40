"""Case data shared by the test files: the small periodic gas the input tests start from and change."""

#: 200 spheres at φ = 0.2 for 1 ms: every key set, so that a test changes one and sees what that does
BASE = {
    "material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9},
    "system": {"n_particles": 200, "phi": 0.2, "seed": 1},
    "initial": {"T_k": 0.01},
    "run": {"duration": 1e-3},
}
