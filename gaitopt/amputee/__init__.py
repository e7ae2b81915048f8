"""The amputee studies: asymmetry, stability constraints, symmetrize and loci."""
