"""Neural networks (the ground floor, importing nothing from the project): the static MLP of Chapter 3 and its training, the dynamical network and identification of Chapter 4."""
