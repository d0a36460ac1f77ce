// The unused-option check (PETSc's -options_left machinery, applied before the run instead of after).
#include "sph/options_check.hpp"

#include <set>
#include <string>
#include <utility>

namespace sph {
namespace {

std::set<std::pair<std::string, std::string>> &readers() { // (prefix, family)
  static std::set<std::pair<std::string, std::string>> r;
  return r;
}

bool starts_with(const std::string &s, const std::string &p) { return s.rfind(p, 0) == 0; }

/// Whether `word` stands in the option as a whole '_'-separated part (ts_view, ksp_view_mat, but not
/// a misspelt sph_review).
bool has_part(const std::string &o, const std::string &word) {
  for (std::size_t at = o.find(word); at != std::string::npos; at = o.find(word, at + 1)) {
    const std::size_t end = at + word.size();
    if ((at == 0 || o[at - 1] == '_') && (end == o.size() || o[end] == '_')) return true;
  }
  return false;
}

/// Options PETSc queries only when a solve or the run ends (viewers, reasons, the options report).
bool read_late(const std::string &o) {
  return has_part(o, "view") || has_part(o, "converged_reason") || starts_with(o, "options_") ||
         starts_with(o, "log_") || starts_with(o, "malloc_") || starts_with(o, "memory_") || o == "objects_dump";
}

/// The PETSc object family of a left-over option under one of the prefixes this code gives its
/// solvers, as (prefix, family), or ("", "") for an option of no PETSc family.
std::pair<std::string, std::string> family_of(const std::string &o) {
  for (const char *prefix : {"ii_", "cvode_", "arkode_", ""}) {
    if (!starts_with(o, prefix)) continue;
    const std::string rest = o.substr(std::string(prefix).size());
    for (const char *f : {"ts_", "snes_", "ksp_", "pc_", "mat_"})
      if (starts_with(rest, f)) return {prefix, f};
  }
  return {"", ""};
}

} // namespace

void note_options_read(const char *prefix, std::initializer_list<const char *> families) {
  for (const char *f : families) readers().insert({prefix ? prefix : "", f});
}

PetscErrorCode check_unused_options(MPI_Comm comm) {
  PetscFunctionBeginUser;
  PetscInt n;
  char **names, **values;
  PetscCall(PetscOptionsLeftGet(nullptr, &n, &names, &values));
  std::string wrong, idle;
  for (PetscInt i = 0; i < n; ++i) {
    const std::string o = names[i];
    if (read_late(o)) continue;
    const auto pf = family_of(o);
    const bool petsc = !pf.second.empty();
    (petsc && !readers().count(pf) ? idle : wrong) += " -" + o;
  }
  PetscCall(PetscOptionsLeftRestore(nullptr, &n, &names, &values));
  PetscCheck(wrong.empty(), comm, PETSC_ERR_USER, "unknown option%s (misspelled? see sph -help)", wrong.c_str());
  if (!idle.empty())
    PetscCall(PetscPrintf(comm, "sph: warning: no solver of this run reads%s\n", idle.c_str()));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace sph
