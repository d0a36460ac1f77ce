#pragma once
// Small compatibility layer over the PETSc version we build against (3.18).
#include <petscsys.h>

#ifndef PETSC_SUCCESS
#define PETSC_SUCCESS 0
#endif
