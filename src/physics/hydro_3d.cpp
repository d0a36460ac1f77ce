// Instantiates the hydro right-hand side for 3D (one translation unit per dimension so they
// compile in parallel).
#include "hydro_impl.hpp"

template class sph::Hydro<3>;
