"""The model: problem files, anthropometry, feet and the symbolic walker."""
