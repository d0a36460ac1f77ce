// Instantiates the hydro right-hand side for 3D (one translation unit per dimension so they
// compile in parallel).
#include "hydro_impl.hpp"

template class sph::HydroFrame<3>;
template class sph::DensityPass<3>;
template class sph::GradientPass<3>;
template class sph::ForcePass<3>;
template class sph::Hydro<3>;
