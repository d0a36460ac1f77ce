#include "sph/domain.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sph {

Domain::~Domain() { destroy(); }

PetscErrorCode Domain::destroy() {
  PetscFunctionBeginUser;
  if (graph != MPI_COMM_NULL) PetscCallMPI(MPI_Comm_free(&graph));
  graph = MPI_COMM_NULL;
  if (da) PetscCall(DMDestroy(&da));
  da = nullptr;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Domain::choose_process_grid(double halo_depth) {
  PetscFunctionBeginUser;
  PetscInt req[3] = {PETSC_DECIDE, PETSC_DECIDE, PETSC_DECIDE};
  const char *names[3] = {"-da_processors_x", "-da_processors_y", "-da_processors_z"};
  for (int d = 0; d < dim; ++d) PetscCall(PetscOptionsGetInt(nullptr, nullptr, names[d], &req[d], nullptr));
  if (dim == 1) req[0] = size;
  // Every factorisation px*py*pz = size that matches the requests; keep the one with the smallest
  // cut area among those whose subdomains hold the halo, preferring cuts along x on ties.
  double best = std::numeric_limits<double>::max();
  int bestp[3] = {0, 0, 0};
  double best_infeasible_width = 0;
  for (int px = 1; px <= size; ++px) {
    if (size % px) continue;
    for (int py = 1; py <= (dim > 1 ? size / px : 1); ++py) {
      if ((size / px) % py) continue;
      const int pz = size / px / py;
      if (dim < 3 && pz != 1) continue;
      if (dim < 2 && py != 1) continue;
      const int p[3] = {px, py, pz};
      bool ok = true;
      for (int d = 0; d < dim; ++d)
        if (req[d] != PETSC_DECIDE && req[d] != p[d]) ok = false;
      if (!ok) continue;
      // The narrowest subdomain of an even split in whole cells.
      double width = std::numeric_limits<double>::max();
      for (int d = 0; d < dim; ++d) {
        if (p[d] > cells[d]) ok = false;
        width = std::min(width, box.length[d] / cells[d] * (cells[d] / p[d]));
      }
      if (!ok) continue;
      if (width < halo_depth) {
        best_infeasible_width = std::max(best_infeasible_width, width);
        continue;
      }
      double area = 0;
      for (int d = 0; d < dim; ++d) {
        double face = 1;
        for (int e = 0; e < dim; ++e)
          if (e != d) face *= box.length[e];
        area += (p[d] > 1 ? p[d] : 0) * face * (1.0 + 1e-9 * d);
      }
      if (area < best) {
        best = area;
        for (int d = 0; d < 3; ++d) bestp[d] = p[d];
      }
    }
  }
  PetscCheck(bestp[0] > 0, comm, PETSC_ERR_USER,
             "the halo (kernel support %.4g) does not fit into the subdomains of %d ranks on this box "
             "(widest possible subdomain %.4g, or more ranks than cells): use fewer ranks, a larger box or a "
             "higher -scene_resolution",
             halo_depth, size, best_infeasible_width);
  for (int d = 0; d < 3; ++d) procs[d] = bestp[d];
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Domain::reset(MPI_Comm c, const Box &b, int d) {
  PetscFunctionBeginUser;
  PetscCall(destroy());
  comm = c;
  box = b;
  dim = d;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Domain::create(MPI_Comm c, const Box &b, int d, double cell_hint, double halo_depth,
                              const std::array<std::vector<double>, 3> *weights) {
  PetscFunctionBeginUser;
  PetscCall(reset(c, b, d));
  for (int a = 0; a < 3; ++a) {
    // Background cells of a quarter of the hint: fine enough to place balanced subdomain boundaries.
    cells[a] = a < dim ? std::max(1, static_cast<int>(std::floor(4.0 * box.length[a] / cell_hint))) : 1;
    procs[a] = 1;
  }
  for (int a = 0; a < dim; ++a)
    PetscCheck(box.length[a] >= halo_depth || !box.periodic(a), comm, PETSC_ERR_USER,
               "the box (length %.4g along axis %d) cannot hold the kernel support %.4g%s: raise "
               "-scene_resolution or lower -sph_eta%s",
               box.length[a], a, halo_depth, size > 1 ? " (with the migration skin of several ranks)" : "",
               size > 1 ? " or -halo_skin" : "");
  PetscCall(choose_process_grid(halo_depth));

  // Ownership ranges: equal cell counts, or balanced by the given per-cell work.
  for (int a = 0; a < 3; ++a) {
    ownership[a].assign(procs[a], 0);
    if (weights && a < dim && static_cast<int>((*weights)[a].size()) == cells[a]) {
      // Cut where the cumulative work passes each rank's share; every rank keeps enough cells to
      // hold the halo (or one cell).
      const std::vector<double> &w = (*weights)[a];
      const double edge = box.length[a] / cells[a];
      const int minc = std::max(1, static_cast<int>(std::ceil(halo_depth / edge - 1e-9)));
      PetscCheck(minc * procs[a] <= cells[a], comm, PETSC_ERR_USER,
                 "the halo (%.4g) does not fit into %d subdomains along axis %d", halo_depth, procs[a], a);
      double total = 0;
      for (double x : w) total += x;
      int begin = 0;
      double acc = 0;
      for (int p = 0; p < procs[a]; ++p) {
        int end = begin;
        if (p == procs[a] - 1) end = cells[a];
        else {
          const double target = total * (p + 1) / procs[a];
          while (end < cells[a] && acc + 0.5 * w[end] < target) acc += w[end++];
          end = std::max(end, begin + minc);
          end = std::min(end, cells[a] - (procs[a] - 1 - p) * minc);
          acc = 0;
          for (int k = 0; k < end; ++k) acc += w[k];
        }
        ownership[a][p] = end - begin;
        begin = end;
      }
    } else {
      for (int p = 0; p < procs[a]; ++p) ownership[a][p] = cells[a] / procs[a] + (p < cells[a] % procs[a]);
    }
  }
  PetscCall(finish());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Domain::create_fixed(MPI_Comm c, const Box &b, int d, const int cells_in[3], const int procs_in[3],
                                    const std::array<std::vector<PetscInt>, 3> &own) {
  PetscFunctionBeginUser;
  PetscCall(reset(c, b, d));
  PetscCheck(procs_in[0] * procs_in[1] * procs_in[2] == size, comm, PETSC_ERR_ARG_WRONG,
             "the stored process grid %dx%dx%d does not match %d ranks", procs_in[0], procs_in[1], procs_in[2], size);
  for (int a = 0; a < 3; ++a) {
    cells[a] = cells_in[a], procs[a] = procs_in[a];
    ownership[a] = own[a];
    PetscInt sum = 0;
    for (PetscInt o : own[a]) sum += o;
    PetscCheck(static_cast<int>(own[a].size()) == procs[a] && sum == cells[a], comm, PETSC_ERR_ARG_WRONG,
               "the stored ownership ranges along axis %d do not match the cell grid", a);
  }
  PetscCall(finish());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Domain::finish() {
  PetscFunctionBeginUser;
  for (int a = 0; a < 3; ++a) {
    edges[a].assign(procs[a] + 1, box.lo[a]);
    PetscInt acc = 0;
    for (int p = 0; p < procs[a]; ++p) {
      acc += ownership[a][p];
      edges[a][p + 1] = box.lo[a] + box.length[a] * static_cast<double>(acc) / cells[a];
    }
    edges[a][procs[a]] = box.hi(a);
  }

  auto bt = [&](int a) { return box.periodic(a) ? DM_BOUNDARY_PERIODIC : DM_BOUNDARY_NONE; };
  if (dim == 1) {
    PetscCall(DMDACreate1d(comm, bt(0), cells[0], 1, 1, ownership[0].data(), &da));
  } else if (dim == 2) {
    PetscCall(DMDACreate2d(comm, bt(0), bt(1), DMDA_STENCIL_BOX, cells[0], cells[1], procs[0], procs[1], 1, 1,
                           ownership[0].data(), ownership[1].data(), &da));
  } else {
    PetscCall(DMDACreate3d(comm, bt(0), bt(1), bt(2), DMDA_STENCIL_BOX, cells[0], cells[1], cells[2], procs[0],
                           procs[1], procs[2], 1, 1, ownership[0].data(), ownership[1].data(),
                           ownership[2].data(), &da));
  }
  PetscCall(DMSetUp(da));
  PetscCall(DMDASetUniformCoordinates(da, box.lo[0], box.hi(0), box.lo[1], box.hi(1), box.lo[2], box.hi(2)));
  // This rank's position in the DMDA process grid (rank = i + px (j + py k)).
  coord[0] = rank % procs[0];
  coord[1] = (rank / procs[0]) % procs[1];
  coord[2] = rank / (procs[0] * procs[1]);
  PetscInt xs, ys, zs, xm, ym, zm;
  PetscCall(DMDAGetCorners(da, &xs, &ys, &zs, &xm, &ym, &zm));
  const PetscInt starts[3] = {xs, ys, zs};
  for (int a = 0; a < 3; ++a) {
    lo[a] = edges[a][coord[a]];
    hi[a] = edges[a][coord[a] + 1];
    if (a < dim) {
      PetscInt acc = 0;
      for (int p = 0; p < coord[a]; ++p) acc += ownership[a][p];
      PetscCheck(acc == starts[a], comm, PETSC_ERR_PLIB, "DMDA ownership disagrees with the chosen process grid");
    }
  }
  PetscCall(build_graph());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Domain::build_graph() {
  PetscFunctionBeginUser;
  neighbours.clear();
  const int span[3] = {1, dim > 1 ? 1 : 0, dim > 2 ? 1 : 0};
  for (int oz = -span[2]; oz <= span[2]; ++oz)
    for (int oy = -span[1]; oy <= span[1]; ++oy)
      for (int ox = -span[0]; ox <= span[0]; ++ox) {
        const int o[3] = {ox, oy, oz};
        int c[3];
        bool valid = true;
        for (int a = 0; a < 3; ++a) {
          c[a] = coord[a] + o[a];
          if (c[a] < 0 || c[a] >= procs[a]) {
            if (!box.periodic(a)) valid = false;
            c[a] = (c[a] + procs[a]) % procs[a];
          }
        }
        if (!valid) continue;
        const int r = rank_of(c);
        if (r != rank && std::find(neighbours.begin(), neighbours.end(), r) == neighbours.end())
          neighbours.push_back(r);
      }
  std::sort(neighbours.begin(), neighbours.end());
  const int n = static_cast<int>(neighbours.size());
  PetscCallMPI(MPI_Dist_graph_create_adjacent(comm, n, neighbours.data(), MPI_UNWEIGHTED, n, neighbours.data(),
                                              MPI_UNWEIGHTED, MPI_INFO_NULL, 0, &graph));
  PetscFunctionReturn(PETSC_SUCCESS);
}

int Domain::owner(const double *x) const {
  int c[3] = {0, 0, 0};
  for (int a = 0; a < dim; ++a) {
    const std::vector<double> &e = edges[a];
    const int p = static_cast<int>(std::upper_bound(e.begin() + 1, e.end() - 1, x[a]) - (e.begin() + 1));
    c[a] = std::min(std::max(p, 0), procs[a] - 1);
  }
  return rank_of(c);
}

bool Domain::can_balance(double halo_depth) const {
  for (int a = 0; a < dim; ++a) {
    const double edge = box.length[a] / cells[a];
    const int minc = std::max(1, static_cast<int>(std::ceil(halo_depth / edge - 1e-9)));
    if (minc * procs[a] > cells[a]) return false;
  }
  return true;
}

PetscErrorCode Domain::imbalance(MPI_Comm comm, long long n_local, double *ratio) {
  PetscFunctionBeginUser;
  long long mx, sum;
  int size;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCallMPI(MPI_Allreduce(&n_local, &mx, 1, MPI_LONG_LONG, MPI_MAX, comm));
  PetscCallMPI(MPI_Allreduce(&n_local, &sum, 1, MPI_LONG_LONG, MPI_SUM, comm));
  *ratio = sum > 0 ? static_cast<double>(mx) * size / static_cast<double>(sum) : 1.0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

double Domain::min_width() const {
  double w = std::numeric_limits<double>::max();
  for (int a = 0; a < dim; ++a)
    for (int p = 0; p < procs[a]; ++p) w = std::min(w, edges[a][p + 1] - edges[a][p]);
  return w;
}

} // namespace sph
