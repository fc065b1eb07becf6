"""Published figures of the MSc thesis, quoted beside this project's results.

Source: ``../shared/seeds/001_e18d7ee26028ebcd.txt``. Feature-set results: sections
5.3.1.1-5.3.2.3 (loss = MSE and MAE on the validation manoeuvres of each type).
Envelope cases: Tables 6.1-6.6 (Cm; loss and MAE on the linear-region,
nonlinear-region and full-envelope test manoeuvres). Values exactly as printed, including
the thesis' CL feature-set-2 MAE of 5.994e-03, which is larger than its
feature-set-1 MAE despite a 5x lower loss (probably a typo for 5.994e-04).
"""

__all__ = ["FEATURE_SET_RESULTS", "ENVELOPE_RESULTS"]

#: coefficient -> feature set (1 or 2) -> (loss, mae); thesis section in the comment.
FEATURE_SET_RESULTS = {
    "CD": {1: (1.7749e-06, 1.1369e-03), 2: (5.8797e-07, 3.7995e-04)},    # 5.3.1.1
    "CL": {1: (3.2122e-06, 1.01e-03), 2: (5.9862e-07, 5.994e-03)},      # 5.3.1.2
    "Cm": {1: (2.2787e-05, 3.3e-03), 2: (1.7851e-05, 2.9e-03)},          # 5.3.1.3
    "CY": {1: (2.6168e-06, 9.5659e-04), 2: (6.9633e-07, 4.7638e-04)},    # 5.3.2.1
    "Cl": {1: (6.8571e-07, 5.0453e-04), 2: (1.8212e-08, 6.3345e-05)},    # 5.3.2.2 (CR)
    "Cn": {1: (5.3152e-07, 3.2577e-04), 2: (5.6619e-08, 1.3118e-04)},    # 5.3.2.3
}

#: case name -> region -> (loss, mae); Tables 6.1-6.6.
ENVELOPE_RESULTS = {
    "1_nonlinear_sparse": {"linear": (2.8094e-05, 2.5e-03), "nonlinear": (1.0153e-05, 1.8e-03),
                           "full": (1.98e-05, 2.2e-03)},
    "2_nonlinear_dense": {"linear": (1.7441e-05, 1.6e-03), "nonlinear": (6.7685e-06, 1.2e-03),
                          "full": (1.25e-05, 1.4e-03)},
    "3_linear_sparse": {"linear": (1.5070e-05, 1.3e-03), "nonlinear": (3.7317e-05, 3.1e-03),
                        "full": (2.53e-05, 2.1e-03)},
    "4_linear_dense": {"linear": (7.325e-06, 8.3e-04), "nonlinear": (1.4516e-04, 7.0e-03),
                       "full": (7.07e-05, 3.6e-03)},
    "5_full_sparse": {"linear": (1.1962e-05, 1.2e-03), "nonlinear": (5.9117e-06, 1.2e-03),
                      "full": (9.18e-06, 1.2e-03)},
    "6_full_dense": {"linear": (7.921e-06, 9.1e-04), "nonlinear": (3.8251e-06, 8.0e-04),
                     "full": (6.04e-06, 9.0e-04)},
}
