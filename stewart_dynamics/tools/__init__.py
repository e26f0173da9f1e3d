"""Tools over the library: bags, trajectories, plots and the ``stewart-dynamics`` command."""
