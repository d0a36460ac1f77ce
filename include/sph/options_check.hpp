#pragma once
// Options that nothing read are mistakes: the check that refuses them before a run writes anything.
#include "sph/common.hpp"

#include <initializer_list>

namespace sph {

/// Records that a PETSc object with options prefix `prefix` ("" for none) has read its options
/// (XSetFromOptions) for the option families `families` ("ts_", "snes_", "ksp_", "pc_", "mat_"), so a
/// left-over option of such a family under that prefix is a misspelling rather than an option for an
/// object this run does not create. Call after each XSetFromOptions.
void note_options_read(const char *prefix, std::initializer_list<const char *> families);

/// Every option in the database that no one has read is an error (one line naming them all), except
/// (a) those PETSc reads only at the end of a solve or of the run (-ts_view, -*_converged_reason,
/// -options_left, -log_view, ...), which pass, and (b) options of a PETSc family under a prefix no
/// object of this run read (e.g. -ii_ksp_type without -velocity_separation ii), which get one
/// warning naming them. Collective; call after every object has read its options and before any
/// output is written.
PetscErrorCode check_unused_options(MPI_Comm comm);

} // namespace sph
