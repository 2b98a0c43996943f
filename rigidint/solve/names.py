"""The engine names (``--engine``, ``run.engine``), without importing any linear algebra."""

#: name -> what it is; "auto" is the fastest exact one available
ENGINES = {
    "auto": "the fastest exact engine available: cholmod (if scikit-sparse imports) above "
    "3,000 DOF, else lowrank",
    "reference": "assemble and factorize K for every state (the 1987 way; the oracle)",
    "lowrank": "one cached factorization, each crack a rank-one product-form update; exact",
    "cholmod": "CHOLMOD factor downdated in place per crack (optional: scikit-sparse); exact",
}
