// Instantiates the hydro right-hand side for 2D (one translation unit per dimension so they
// compile in parallel).
#include "hydro_impl.hpp"

template class sph::Hydro<2>;
