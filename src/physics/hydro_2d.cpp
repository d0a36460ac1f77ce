// Instantiates the hydro right-hand side for 2D (one translation unit per dimension so they
// compile in parallel).
#include "hydro_impl.hpp"

template class sph::HydroFrame<2>;
template class sph::DensityPass<2>;
template class sph::GradientPass<2>;
template class sph::ForcePass<2>;
template class sph::Hydro<2>;
