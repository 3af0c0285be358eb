"""Control laws, one module per family (ibvs.py today; pbvs.py and others to come)."""
