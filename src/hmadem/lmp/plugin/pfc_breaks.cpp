/* hmadem: compute hmadem/pfc/breaks and the plugin entry point (lammpsplugin_init)
   registering it, bond_style hmadem/pfc (pfc_bond.h, pfc_bond.cpp), fix hmadem/pfc/state
   (fix_pfc_state.cpp) and fix hmadem/low_mode (low_mode.cpp). */

#include "pfc_bond.h"

namespace LAMMPS_NS {

/* ---------------------------------------------------------------------------
   compute ID group hmadem/pfc/breaks: global vector of 4 x nbondtypes counts,
   for bond type T (1-based) at index 4 (T-1) + k: k = 0 intact, 1 broken in
   tension, 2 in shear, 3 in bending (c_ID[4*(T-1)+k+1] in LAMMPS's 1-based
   indexing). Counted from the per-bond state, so it survives restarts; the group
   is ignored (all bonds). Bonds never computed yet count as intact.
--------------------------------------------------------------------------- */

class ComputeHmademPFCBreaks : public Compute {
 public:
  ComputeHmademPFCBreaks(LAMMPS *lmp, int narg, char **arg) : Compute(lmp, narg, arg)
  {
    if (narg != 3) error->all(FLERR, "compute hmadem/pfc/breaks takes no arguments");
    vector_flag = 1;
    size_vector = 4 * atom->nbondtypes;
    extvector = 1;
    vector = new double[size_vector];
    local = new double[size_vector];
  }
  ~ComputeHmademPFCBreaks() override
  {
    delete[] vector;
    delete[] local;
  }
  void init() override
  {
    if (!force->bond_match("hmadem/pfc"))
      error->all(FLERR, "compute hmadem/pfc/breaks needs bond_style hmadem/pfc");
  }
  void compute_vector() override
  {
    invoked_vector = update->ntimestep;
    for (int k = 0; k < size_vector; k++) local[k] = 0.0;
    auto fstate = dynamic_cast<FixHmademPFCState *>(modify->get_fix_by_id(STATE_FIX_ID));
    const int newton_bond = force->newton_bond;
    for (int i = 0; i < atom->nlocal; i++) {
      for (int m = 0; m < atom->num_bond[i]; m++) {
        const int type = atom->bond_type[i][m];
        if (type <= 0 || type > atom->nbondtypes) continue;
        if (!newton_bond && atom->tag[i] > atom->bond_atom[i][m]) continue;
        int k = 0;
        const double *st = fstate ? fstate->slot_state(i, m) : nullptr;
        if (st) {
          const int fl = (int) st[S_FLAG];
          if (fl >= 2 && fl <= 4) k = fl - 1;
        }
        local[4 * (type - 1) + k] += 1.0;
      }
    }
    MPI_Allreduce(local, vector, size_vector, MPI_DOUBLE, MPI_SUM, world);
  }

 private:
  double *local;
};

}    // namespace LAMMPS_NS

/* ------------------------------------------------------------------------- */

static Bond *pfc_bond_creator(LAMMPS *lmp)
{
  return new BondHmademPFC(lmp);
}

static Compute *pfc_breaks_creator(LAMMPS *lmp, int argc, char **argv)
{
  return new ComputeHmademPFCBreaks(lmp, argc, argv);
}

static Fix *pfc_state_creator(LAMMPS *lmp, int argc, char **argv)
{
  return new FixHmademPFCState(lmp, argc, argv);
}

// low_mode.cpp
LAMMPS_NS::Fix *hmadem_low_mode_creator(LAMMPS_NS::LAMMPS *lmp, int argc, char **argv);

extern "C" __attribute__((visibility("default"))) void lammpsplugin_init(void *lmp, void *handle, void *regfunc)
{
  lammpsplugin_t plugin;
  auto register_plugin = (lammpsplugin_regfunc) regfunc;
  // the LAMMPS version compiled against, so that LAMMPS's loader refuses the plugin in
  // another version (the build passes -DHMADEM_LAMMPS_VERSION="22 Jul 2025"; the wheel
  // ships no version.h). Without it, the running version: the check then always passes.
#if defined(HMADEM_LAMMPS_VERSION)
  plugin.version = HMADEM_LAMMPS_VERSION;
#elif defined(LAMMPS_VERSION)
  plugin.version = LAMMPS_VERSION;
#else
  plugin.version = static_cast<LAMMPS *>(lmp)->version;
#endif
  plugin.style = "bond";
  plugin.name = "hmadem/pfc";
  plugin.info = "hmadem: PFC2D contact and parallel bonds for 2d disks";
  plugin.author = "hmadem developers";
  plugin.creator.v1 = (lammpsplugin_factory1 *) &pfc_bond_creator;
  plugin.handle = handle;
  (*register_plugin)(&plugin, lmp);

  plugin.style = "compute";
  plugin.name = "hmadem/pfc/breaks";
  plugin.info = "hmadem: counts of intact and broken hmadem/pfc bonds per type and mode";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &pfc_breaks_creator;
  (*register_plugin)(&plugin, lmp);

  plugin.style = "fix";
  plugin.name = STATE_FIX_STYLE;
  plugin.info = "hmadem: per-bond state of bond_style hmadem/pfc (created by the style)";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &pfc_state_creator;
  (*register_plugin)(&plugin, lmp);

  plugin.style = "fix";
  plugin.name = "hmadem/low_mode";
  plugin.info = "hmadem: mass-proportional damping relative to the plates' affine motion";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &hmadem_low_mode_creator;
  (*register_plugin)(&plugin, lmp);
}
