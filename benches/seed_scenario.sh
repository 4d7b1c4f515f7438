#!/usr/bin/env bash
# The C++ programs' lattice (../shared/bench/lattice_*.cpp) as a scenario of the host tool, on
# standard output: (C+1) x (C+1) nodes at spacing 0.025, k = 1, b = 0.2 on the relative
# velocity, m = 1, boundary pinned, the 3 x 3 centre block moved by 0.005 C in x and y (the
# C++ in-plane pinch), Forward Euler, dt = 0.01, STEPS sub-steps, frames at the start and the
# end. `grid` is a `[lattice]` (the tool runs it on the lattice kernel); `list` gives the same
# springs as a `[[spring]]` list in lattice_springs.cpp's order.
#
#   benches/seed_scenario.sh C STEPS grid|list > FILE
set -euo pipefail
[ $# -eq 3 ] && [ "$3" = grid -o "$3" = list ] || { echo "usage: $0 C STEPS grid|list" >&2; exit 2; }
awk -v c="$1" -v steps="$2" -v kind="$3" 'BEGIN {
    s = 0.005 * c
    printf "[simulation]\nscalar = \"f32\"\ndimensions = 3\nintegrator = \"forward-euler\"\n"
    printf "dt = 0.01\nsteps = %d\noutput_every = %d\n\n", steps, steps
    printf "[lattice]\ncells = [%d, %d]\nspacing = 0.025\nstiffness = 1.0\ndamping = 0.2\n", c, c
    printf "mass = 1.0\npinned = \"boundary\"\nblock = { size = 3, offset = [%.17g, %.17g, 0.0] }\n", s, s
    if (kind != "list") exit
    printf "springs = false\n\n"
    r = c + 1
    for (i = 0; i < r; i++) for (j = 0; j < r; j++) {
        if (i + 1 < r) printf "[[spring]]\na = %d\nb = %d\nstiffness = 1.0\ndamping = 0.2\n", i * r + j, (i + 1) * r + j
        if (j + 1 < r) printf "[[spring]]\na = %d\nb = %d\nstiffness = 1.0\ndamping = 0.2\n", i * r + j, i * r + j + 1
    }
}'
