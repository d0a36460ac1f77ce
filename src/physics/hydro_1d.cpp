// Instantiates the hydro right-hand side for 1D (one translation unit per dimension so they
// compile in parallel).
#include "hydro_impl.hpp"

template class sph::HydroFrame<1>;
template class sph::DensityPass<1>;
template class sph::GradientPass<1>;
template class sph::ForcePass<1>;
template class sph::Hydro<1>;
