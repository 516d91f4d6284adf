/* hmadem: fix ID group hmadem/low_mode g y_bot H0 v_name

   The low-mode damping of lammps_inputs/common.in (deck variable mass_damping_per_s):
   on every atom of the group the force -g m (v - v_plate(y)), with the plates' affine
   velocity field v_plate = (0, vtop (y - y_bot) / H0) and vtop the value of the
   equal-style variable v_name (the top plate's velocity, m/s) at this step.
   Mass-proportional (Rayleigh alpha) damping relative to the loading: a mode of angular
   frequency w is damped at the ratio g / (2 w), steady loading feels nothing, the stable
   step is unchanged. Needs per-atom masses (atom_style bpm/sphere). The same force as
   the deck's fix addforce with two atom-style variables, at a fraction of its cost. */

#include "pfc_bond.h"

#include "input.h"
#include "variable.h"

namespace LAMMPS_NS {

class FixHmademLowMode : public Fix {
 public:
  FixHmademLowMode(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg)
  {
    if (narg != 7) error->all(FLERR, "fix hmadem/low_mode needs 4 values: g y_bot H0 v_name");
    gamma = utils::numeric(FLERR, arg[3], false, lmp);
    ybot = utils::numeric(FLERR, arg[4], false, lmp);
    h0 = utils::numeric(FLERR, arg[5], false, lmp);
    if (!(gamma >= 0.0)) error->all(FLERR, "fix hmadem/low_mode: g must be >= 0 (1/s)");
    if (!(h0 > 0.0)) error->all(FLERR, "fix hmadem/low_mode: H0 must be > 0 (m)");
    if (strncmp(arg[6], "v_", 2) != 0 || arg[6][2] == '\0')
      error->all(FLERR, "fix hmadem/low_mode: the plate velocity must be given as v_name");
    vname = std::string(arg[6] + 2);
    if (!atom->rmass_flag) error->all(FLERR, "fix hmadem/low_mode needs per-atom masses");
  }

  int setmask() override { return FixConst::POST_FORCE; }

  void init() override
  {
    ivar = input->variable->find(vname.c_str());
    if (ivar < 0) error->all(FLERR, ("fix hmadem/low_mode: no variable " + vname).c_str());
    if (!input->variable->equalstyle(ivar))
      error->all(FLERR, ("fix hmadem/low_mode: variable " + vname + " is not equal-style").c_str());
  }

  void setup(int vflag) override { post_force(vflag); }

  void post_force(int) override
  {
    const double vtop = input->variable->compute_equal(ivar);
    double **x = atom->x, **v = atom->v, **f = atom->f;
    const double *rmass = atom->rmass;
    const int *mask = atom->mask;
    const int nlocal = atom->nlocal;
    // the operations in the order of the deck's atom-style formula, so the two agree
    // to the last bit
    for (int i = 0; i < nlocal; i++) {
      if (!(mask[i] & groupbit)) continue;
      const double gm = -gamma * rmass[i];
      f[i][0] += gm * v[i][0];
      f[i][1] += gm * (v[i][1] - vtop * (x[i][1] - ybot) / h0);
    }
  }

 private:
  double gamma, ybot, h0;
  std::string vname;
  int ivar = -1;
};

}    // namespace LAMMPS_NS

LAMMPS_NS::Fix *hmadem_low_mode_creator(LAMMPS_NS::LAMMPS *lmp, int argc, char **argv)
{
  return new LAMMPS_NS::FixHmademLowMode(lmp, argc, argv);
}
