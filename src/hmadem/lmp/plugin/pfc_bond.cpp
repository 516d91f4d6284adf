/* ---------------------------------------------------------------------------
   hmadem: PFC2D's contact and parallel bonds as a LAMMPS bond style (plugin).

   bond_style hmadem/pfc [thickness t] [breaks FILE]
   bond_coeff T kn ks Sn Ss mu lambda kpn kps sigma_pt tau_po gamma_n gamma_s gamma_r
   compute    ID all hmadem/pfc/breaks      (global vector, see below)

   2D disks rotating about z (atom_style bpm/sphere: quat, omega, torque, radius),
   SI units. Full description, equations and test coverage: docs/pfc-bond.md.

   Coefficients (per bond type), in this order:
     kn, ks       N/m    contact springs (normal, shear) at the contact point
     Sn, Ss       N      contact-bond tensile / shear strength (<= 0: never breaks);
                         used only when lambda == 0 (contact bond)
     mu           -      friction coefficient of the contact left after a break
                         (and of the compression-only contact beside a parallel bond)
     lambda       -      parallel-bond radius multiplier: R_p = lambda min(Ri, Rj);
                         0 = contact bond (no beam)
     kpn, kps     Pa/m   parallel-bond normal / shear stiffness per area
     sigma_pt     Pa     parallel-bond tensile strength (<= 0: never breaks)
     tau_po       Pa     parallel-bond shear strength (<= 0: never breaks)
     gamma_n      N s/m  normal dashpot of an intact bond
     gamma_s      N s/m  shear dashpot of an intact bond
     gamma_r      N m s  rotational dashpot of an intact bond (relative spin)

   Kinematics (a = lower atom ID, b = higher, r = x_b - x_a, L = |r|, n = r / L,
   t = z x n; reference L0, phi0, theta0 taken when the bond is first computed):
     alpha_a = theta_a - theta_a0 - (phi - phi0), alpha_b likewise (rotation of
     each disk relative to the bond line), d_a = L0 Ra/(Ra+Rb), d_b = L0 Rb/(Ra+Rb)
     Un = L - L0 (tension +), Us = -(d_a alpha_a + d_b alpha_b), dtheta = alpha_b - alpha_a
   Contact bond (lambda = 0): T = kn Un, S = ks Us; breaks if T >= Sn (tension)
     or |S| >= Ss (shear).
   Parallel bond (lambda > 0): A = 2 R_p t, I = 2 R_p^3 t / 3;
     Tp = kpn A Un, Sp = kps A Us, Mp = kpn I dtheta, plus the frictional contact
     (compression-only kn, incremental ks limited by mu |Fn|);
     breaks if Tp/A + |Mp| R_p/I >= sigma_pt (tension, or bending when the moment
     term is the larger) or |Sp|/A >= tau_po (shear).
   Forces: on a: +T n + S (L0/L) t; on b: the opposite; torques tau_a = d_a S + M,
   tau_b = d_b S - M (exactly conservative for intact bonds without dashpots).
   After a break the pair stays a frictional contact computed here (the bond keeps
   its type, so the special list never changes): compression-only kn with the
   normal dashpot, shear incremental ks limited by mu Fn, carried over from the
   bond at the break.

   Per-bond state: fix property/atom d2_hmadem_pfc_state (ID HMADEM_PFC_STATE),
   NS doubles per bond slot of each atom: it migrates with atoms and goes into
   binary restarts (load the plugin before read_restart).
--------------------------------------------------------------------------- */

#include "atom.h"
#include "bond.h"
#include "comm.h"
#include "compute.h"
#include "domain.h"
#include "error.h"
#include "fix.h"
#include "force.h"
#include "lammps.h"
#include "memory.h"
#include "modify.h"
#include "neighbor.h"
#include "update.h"
#include "utils.h"

#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <string>
#include <unistd.h>
#include <vector>

#if __has_include("lammpsplugin.h")
#include "lammpsplugin.h"
#else
// the plugin record of LAMMPS's src/PLUGIN/lammpsplugin.h (the wheel does not ship it)
extern "C" {
typedef void *(lammpsplugin_factory1)(void *);
typedef void *(lammpsplugin_factory2)(void *, int, char **);
typedef struct {
  const char *version;
  const char *style;
  const char *name;
  const char *info;
  const char *author;
  union {
    lammpsplugin_factory1 *v1;
    lammpsplugin_factory2 *v2;
  } creator;
  void *handle;
} lammpsplugin_t;
typedef void (*lammpsplugin_regfunc)(lammpsplugin_t *, void *);
void lammpsplugin_init(void *, void *, void *);
}
#endif

using namespace LAMMPS_NS;

namespace {

// state layout per bond slot
enum {
  S_FLAG = 0,    // 0 uninitialised, 1 intact, 2 + mode broken (mode 0 tension, 1 shear, 2 bending)
  S_PARTNER,     // sum of the two atom IDs (checked: slots that moved are re-initialised)
  S_L0,          // reference length (m)
  S_CA_RE,       // exp(-i (theta_a0 - phi0)), the reference of atom a
  S_CA_IM,
  S_CB_RE,       // exp(-i (theta_b0 - phi0)), the reference of atom b
  S_CB_IM,
  S_SC,          // shear force of the frictional contact (N), S convention
  S_AA_PREV,     // alpha_a at the previous evaluation (for the contact increments)
  S_AB_PREV,     // alpha_b at the previous evaluation
  S_DA,          // d_a = L0 Ra / (Ra + Rb), the lever arm of atom a (m)
  S_RMIN,        // min(Ra, Rb) (m)
  S_LC,          // contact reference length min(L0, Ra + Rb) (m)
  NS
};

enum { MODE_TENSION = 0, MODE_SHEAR = 1, MODE_BENDING = 2, NMODES = 3 };
const char *const MODE_NAMES[NMODES] = {"tension", "shear", "bending"};

const char *const STATE_FIX_ID = "HMADEM_PFC_STATE";
const char *const STATE_NAME = "hmadem_pfc_state";    // d2_ prefix in the fix command

inline double wrap_pi(double x) { return std::remainder(x, 2.0 * M_PI); }

// the angle of the unit complex number (c, s): for c > 0 and |s| <= 0.05 by the series
// of asin (relative error < 1e-16, no division), else atan2. Bonds rotate little, and
// atan2 would be most of a bond's cost.
inline double angle_of(double s, double c)
{
  if (c > 0.0 && fabs(s) <= 0.05) {
    const double s2 = s * s;
    return s * (1.0 + s2 * (1.0 / 6.0 + s2 * (3.0 / 40.0 + s2 * (5.0 / 112.0 + s2 * (35.0 / 1152.0 + s2 * (63.0 / 2816.0))))));
  }
  return atan2(s, c);
}

}    // namespace

namespace LAMMPS_NS {

class BondHmademPFC : public Bond {
 public:
  BondHmademPFC(LAMMPS *lmp);
  ~BondHmademPFC() override;
  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double equilibrium_distance(int) override;
  void write_restart(FILE *) override;
  void read_restart(FILE *) override;
  void write_restart_settings(FILE *) override;
  void read_restart_settings(FILE *) override;
  double single(int, double, int, int, double &) override;

  int state_index() const { return istate; }
  int state_cols() const { return ncols; }

 protected:
  // coefficients, per type
  double *kn, *ks, *sn, *ss, *mu, *lam, *kpn, *kps, *spt, *tpo, *gn, *gs, *gr;
  std::vector<char> damped;    // per type: any dashpot > 0
  double thickness;
  std::string breaks_file;
  int breaks_fd;
  double rmax_estimate;

  int istate, ncols;
  std::vector<int> slot_cache;    // 2 per bondlist entry

  void allocate();
  void open_breaks();
  void find_state();
  int find_slot(int i, tagint partner, int &cache);
};

/* ------------------------------------------------------------------------- */

BondHmademPFC::BondHmademPFC(LAMMPS *lmp) : Bond(lmp)
{
  partial_flag = 1;
  writedata = 0;
  single_extra = 1;
  svector = new double[1];
  thickness = 1.0;
  breaks_fd = -1;
  rmax_estimate = 0.0;
  istate = -1;
  ncols = 0;
  kn = ks = sn = ss = mu = lam = kpn = kps = spt = tpo = gn = gs = gr = nullptr;
}

BondHmademPFC::~BondHmademPFC()
{
  delete[] svector;
  if (breaks_fd >= 0) ::close(breaks_fd);
  if (allocated) {
    memory->destroy(setflag);
    double **arrs[] = {&kn, &ks, &sn, &ss, &mu, &lam, &kpn, &kps, &spt, &tpo, &gn, &gs, &gr};
    for (auto p : arrs) memory->destroy(*p);
  }
}

void BondHmademPFC::allocate()
{
  allocated = 1;
  const int np1 = atom->nbondtypes + 1;
  memory->create(setflag, np1, "bond:setflag");
  for (int i = 1; i < np1; i++) setflag[i] = 0;
  double **arrs[] = {&kn, &ks, &sn, &ss, &mu, &lam, &kpn, &kps, &spt, &tpo, &gn, &gs, &gr};
  for (auto p : arrs) {
    memory->create(*p, np1, "bond:hmadem/pfc");
    for (int i = 0; i < np1; i++) (*p)[i] = 0.0;
  }
}

/* ------------------------------------------------------------------------- */

void BondHmademPFC::settings(int narg, char **arg)
{
  int iarg = 0;
  while (iarg < narg) {
    if (strcmp(arg[iarg], "thickness") == 0) {
      if (iarg + 2 > narg) error->all(FLERR, "bond_style hmadem/pfc: thickness needs a value");
      thickness = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      if (!(thickness > 0.0)) error->all(FLERR, "bond_style hmadem/pfc: thickness must be > 0");
      iarg += 2;
    } else if (strcmp(arg[iarg], "breaks") == 0) {
      if (iarg + 2 > narg) error->all(FLERR, "bond_style hmadem/pfc: breaks needs a file name");
      breaks_file = arg[iarg + 1];
      iarg += 2;
    } else {
      error->all(FLERR, "bond_style hmadem/pfc: unknown keyword {} (expected thickness, breaks)",
                 arg[iarg]);
    }
  }
  open_breaks();
}

// appended to by every rank with O_APPEND, one write() per step (whole lines)
void BondHmademPFC::open_breaks()
{
  if (breaks_fd >= 0) {
    ::close(breaks_fd);
    breaks_fd = -1;
  }
  if (breaks_file.empty()) return;
  int ok = 1;
  if (comm->me == 0) {
    int fd = ::open(breaks_file.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd < 0) {
      ok = 0;
    } else {
      if (::lseek(fd, 0, SEEK_END) == 0) {
        const char *hdr = "# hmadem/pfc breaks: step type id1 id2 mode x_m y_m Fn_N Fs_N M_Nm\n";
        if (::write(fd, hdr, strlen(hdr)) < 0) ok = 0;
      }
      ::close(fd);
    }
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, world);
  if (!ok) error->all(FLERR, "bond_style hmadem/pfc: cannot open breaks file {}", breaks_file);
  breaks_fd = ::open(breaks_file.c_str(), O_WRONLY | O_APPEND);
  if (breaks_fd < 0)
    error->one(FLERR, "bond_style hmadem/pfc: cannot open breaks file {}", breaks_file);
}

/* ------------------------------------------------------------------------- */

void BondHmademPFC::coeff(int narg, char **arg)
{
  if (narg != 14)
    error->all(FLERR,
               "bond_coeff for hmadem/pfc needs 14 values: type kn ks Sn Ss mu lambda kpn kps "
               "sigma_pt tau_po gamma_n gamma_s gamma_r");
  if (!allocated) allocate();
  int ilo, ihi;
  utils::bounds(FLERR, arg[0], 1, atom->nbondtypes, ilo, ihi, error);
  double v[13];
  for (int k = 0; k < 13; k++) v[k] = utils::numeric(FLERR, arg[k + 1], false, lmp);
  const char *names[13] = {"kn", "ks", "Sn", "Ss", "mu", "lambda", "kpn", "kps",
                           "sigma_pt", "tau_po", "gamma_n", "gamma_s", "gamma_r"};
  for (int k = 0; k < 13; k++) {
    if (!std::isfinite(v[k])) error->all(FLERR, "bond_coeff hmadem/pfc: {} is not finite", names[k]);
    // strengths may be <= 0 (never breaks); everything else must be >= 0
    if (k != 2 && k != 3 && k != 8 && k != 9 && v[k] < 0.0)
      error->all(FLERR, "bond_coeff hmadem/pfc: {} must be >= 0, got {}", names[k], v[k]);
  }
  int count = 0;
  for (int i = ilo; i <= ihi; i++) {
    kn[i] = v[0]; ks[i] = v[1]; sn[i] = v[2]; ss[i] = v[3]; mu[i] = v[4]; lam[i] = v[5];
    kpn[i] = v[6]; kps[i] = v[7]; spt[i] = v[8]; tpo[i] = v[9];
    gn[i] = v[10]; gs[i] = v[11]; gr[i] = v[12];
    setflag[i] = 1;
    count++;
  }
  if (count == 0) error->all(FLERR, "Incorrect args for bond coefficients");
}

/* ------------------------------------------------------------------------- */

void BondHmademPFC::init_style()
{
  if (!atom->quat_flag || !atom->radius_flag || !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR, "bond_style hmadem/pfc needs atom_style bpm/sphere (quat, radius, omega, torque)");
  if (domain->dimension != 2) error->all(FLERR, "bond_style hmadem/pfc is for 2d (dimension 2) only");
  if (!comm->ghost_velocity) error->all(FLERR, "bond_style hmadem/pfc needs comm_modify vel yes");
  if (force->special_lj[1] != 0.0)
    error->all(FLERR, "bond_style hmadem/pfc needs special_bonds lj 0 ... (bonded pairs off the pair style)");

  damped.assign(atom->nbondtypes + 1, 0);
  for (int i = 1; i <= atom->nbondtypes; i++)
    damped[i] = (gn[i] > 0.0 || gs[i] > 0.0 || gr[i] > 0.0) ? 1 : 0;

  ncols = NS * atom->bond_per_atom;
  Fix *fix = modify->get_fix_by_id(STATE_FIX_ID);
  if (!fix) {
    modify->add_fix(fmt::format("{} all property/atom d2_{} {} ghost no", STATE_FIX_ID, STATE_NAME,
                                ncols));
  }
  find_state();

  // largest radius, for equilibrium_distance()
  double rmax = 0.0;
  for (int i = 0; i < atom->nlocal; i++) rmax = std::max(rmax, atom->radius[i]);
  MPI_Allreduce(&rmax, &rmax_estimate, 1, MPI_DOUBLE, MPI_MAX, world);
}

void BondHmademPFC::find_state()
{
  int flag, cols;
  istate = atom->find_custom(STATE_NAME, flag, cols);
  if (istate < 0 || flag != 1 || cols != ncols)
    error->all(FLERR,
               "bond_style hmadem/pfc: state array d2_{} missing or of the wrong size "
               "(expected {} columns, {} bonds per atom)",
               STATE_NAME, ncols, atom->bond_per_atom);
}

double BondHmademPFC::equilibrium_distance(int /*i*/)
{
  return 2.0 * rmax_estimate;
}

/* ------------------------------------------------------------------------- */

int BondHmademPFC::find_slot(int i, tagint partner, int &cache)
{
  tagint *ba = atom->bond_atom[i];
  if (cache >= 0 && cache < atom->num_bond[i] && ba[cache] == partner) return cache;
  const int nb = atom->num_bond[i];
  for (int m = 0; m < nb; m++)
    if (ba[m] == partner) {
      cache = m;
      return m;
    }
  cache = -1;
  return -1;
}

/* ------------------------------------------------------------------------- */

void BondHmademPFC::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);
  if (istate < 0) find_state();

  double **x = atom->x;
  double **v = atom->v;
  double **f = atom->f;
  double **omega = atom->omega;
  double **torque = atom->torque;
  double **quat = atom->quat;
  double *radius = atom->radius;
  tagint *tag = atom->tag;
  const int nlocal = atom->nlocal;
  const int newton_bond = force->newton_bond;
  int **bondlist = neighbor->bondlist;
  const int nbondlist = neighbor->nbondlist;
  double **state = atom->darray[istate];
  const bigint step = update->ntimestep;

  if ((int) slot_cache.size() < 2 * nbondlist) slot_cache.resize(2 * nbondlist + 1024, -1);
  std::string brk;

  const int PF = 8;    // prefetch distance (bonds): the partner's data is a random access
  for (int n = 0; n < nbondlist; n++) {
    if (n + PF < nbondlist) {
      const int jn = bondlist[n + PF][1];
      __builtin_prefetch(x[jn], 0, 1);
      __builtin_prefetch(quat[jn], 0, 1);
      __builtin_prefetch(f[jn], 1, 1);
      __builtin_prefetch(torque[jn], 1, 1);
      __builtin_prefetch(&tag[jn], 0, 1);
    }
    const int type = bondlist[n][2];
    if (type <= 0) continue;
    // the state is read from the bondlist's own atom (always local: the rows are then
    // read in order) and copied to the partner's slot when it changes
    const int p = bondlist[n][0], q = bondlist[n][1];
    int sp = (p < nlocal) ? find_slot(p, tag[q], slot_cache[2 * n]) : -1;
    int sq = -1;    // the partner's slot: looked up only when the state must be copied
    if (sp < 0) {
      sq = (q < nlocal) ? find_slot(q, tag[p], slot_cache[2 * n + 1]) : -1;
      if (sq < 0) continue;
    }
    double *st = (sp >= 0) ? &state[p][sp * NS] : &state[q][sq * NS];

    // the physics is written for a = lower atom ID, b = higher (the same on every rank)
    int a = p, b = q;
    if (tag[a] > tag[b]) std::swap(a, b);
    const double partner = (double) (tag[a] + tag[b]);    // ID sum: the same in both slots

    const double rx = x[b][0] - x[a][0], ry = x[b][1] - x[a][1];
    const double L = sqrt(rx * rx + ry * ry);
    const double invL = 1.0 / L;
    const double ux = rx * invL, uy = ry * invL;    // n = exp(i phi)
    const double *qa = quat[a], *qb = quat[b];
    // exp(i theta) from a unit quaternion of a rotation about z: (q0^2 - q3^2, 2 q0 q3)
    // (fix nve/bpm/sphere keeps it normalised, and q1 = q2 = 0 in 2d)
    const double za_re = qa[0] * qa[0] - qa[3] * qa[3], za_im = 2.0 * qa[0] * qa[3];
    const double zb_re = qb[0] * qb[0] - qb[3] * qb[3], zb_im = 2.0 * qb[0] * qb[3];
    // z * conj(n): exp(i (theta - phi))
    const double pa_re = za_re * ux + za_im * uy, pa_im = za_im * ux - za_re * uy;
    const double pb_re = zb_re * ux + zb_im * uy, pb_im = zb_im * ux - zb_re * uy;

    bool changed = false;
    if (st[S_FLAG] == 0.0 || st[S_PARTNER] != partner) {
      const double Ra = radius[a], Rb = radius[b];
      st[S_FLAG] = 1.0;
      st[S_PARTNER] = partner;
      st[S_L0] = L;
      st[S_CA_RE] = pa_re; st[S_CA_IM] = -pa_im;
      st[S_CB_RE] = pb_re; st[S_CB_IM] = -pb_im;
      st[S_SC] = 0.0;
      st[S_AA_PREV] = 0.0; st[S_AB_PREV] = 0.0;
      st[S_DA] = L * Ra / (Ra + Rb);
      st[S_RMIN] = std::min(Ra, Rb);
      st[S_LC] = std::min(L, Ra + Rb);    // touching, or L0 if created overlapping
      changed = true;
    }
    const double L0 = st[S_L0];
    // exp(i alpha) = exp(i (theta - phi)) * exp(-i (theta0 - phi0))
    const double ea_re = pa_re * st[S_CA_RE] - pa_im * st[S_CA_IM];
    const double ea_im = pa_re * st[S_CA_IM] + pa_im * st[S_CA_RE];
    const double eb_re = pb_re * st[S_CB_RE] - pb_im * st[S_CB_IM];
    const double eb_im = pb_re * st[S_CB_IM] + pb_im * st[S_CB_RE];
    const double alpha_a = angle_of(ea_im, ea_re);
    const double alpha_b = angle_of(eb_im, eb_re);

    const double da = st[S_DA], db = L0 - da;
    const double Un = L - L0;
    const double Us = -(da * alpha_a + db * alpha_b);
    const double dth = alpha_b - alpha_a;

    // relative velocities: normal, shear at the contact point (dUs/dt), spin; read
    // only when a dashpot of this type needs them
    double vn = 0.0, vs = 0.0, wrel = 0.0;
    if (damped[type]) {
      const double dvx = v[b][0] - v[a][0], dvy = v[b][1] - v[a][1];
      vn = dvx * ux + dvy * uy;
      const double dphidt = (-dvx * uy + dvy * ux) * invL;
      const double wa = omega[a][2], wb = omega[b][2];
      vs = L0 * dphidt - da * wa - db * wb;
      wrel = wb - wa;
    }

    double T = 0.0, S = 0.0, M = 0.0, ebond = 0.0;
    int flag = (int) st[S_FLAG];
    int broke_mode = -1;
    double bT = 0.0, bS = 0.0, bM = 0.0;
    const double gap = L - st[S_LC];

    if (flag == 1) {
      if (lam[type] == 0.0) {
        // contact bond
        T = kn[type] * Un;
        S = ks[type] * Us;
        ebond = 0.5 * (T * Un + S * Us);
        const bool bt = (sn[type] > 0.0 && T >= sn[type]);
        const bool bs = (ss[type] > 0.0 && fabs(S) >= ss[type]);
        if (bt || bs) {
          if (bt && bs)
            broke_mode = (T / sn[type] >= fabs(S) / ss[type]) ? MODE_TENSION : MODE_SHEAR;
          else
            broke_mode = bt ? MODE_TENSION : MODE_SHEAR;
          bT = T; bS = S; bM = 0.0;
          st[S_SC] = S;    // carried over to the frictional contact
          st[S_AA_PREV] = alpha_a;
          st[S_AB_PREV] = alpha_b;
          T = S = ebond = 0.0;    // from here on: the frictional contact alone
        } else {
          T += gn[type] * vn;
          S += gs[type] * vs;
          M = gr[type] * wrel;
        }
      } else {
        // parallel bond: beam + frictional compression-only contact
        const double Rp = lam[type] * st[S_RMIN];
        const double A = 2.0 * Rp * thickness;
        const double I = 2.0 * Rp * Rp * Rp * thickness / 3.0;
        const double Tp = kpn[type] * A * Un;
        const double Sp = kps[type] * A * Us;
        const double Mp = kpn[type] * I * dth;
        const double sig_n = Tp / A, sig_m = fabs(Mp) * Rp / I;
        const double tau = fabs(Sp) / A;
        const bool bt = (spt[type] > 0.0 && sig_n + sig_m >= spt[type]);
        const bool bs = (tpo[type] > 0.0 && tau >= tpo[type]);
        if (bt || bs) {
          if (bt && bs)
            broke_mode = ((sig_n + sig_m) / spt[type] >= tau / tpo[type])
                ? (sig_m > sig_n ? MODE_BENDING : MODE_TENSION)
                : MODE_SHEAR;
          else if (bt)
            broke_mode = (sig_m > sig_n) ? MODE_BENDING : MODE_TENSION;
          else
            broke_mode = MODE_SHEAR;
          bT = Tp; bS = Sp; bM = Mp;
        } else {
          T = Tp + gn[type] * vn;
          S = Sp + gs[type] * vs;
          M = Mp + gr[type] * wrel;
          ebond = 0.5 * (Tp * Un + Sp * Us + Mp * dth);
        }
      }
      if (broke_mode >= 0) {
        flag = 2 + broke_mode;
        st[S_FLAG] = (double) flag;
        changed = true;
        if (newton_bond || a < nlocal) {
          brk += fmt::format("{} {} {} {} {} {:.9g} {:.9g} {:.9g} {:.9g} {:.9g}\n", step, type,
                             tag[a], tag[b], MODE_NAMES[broke_mode], 0.5 * (x[a][0] + x[b][0]),
                             0.5 * (x[a][1] + x[b][1]), bT, bS, bM);
        }
      }
    }

    // frictional contact: beside an intact parallel bond, or what is left after a break
    if (flag >= 2 || (flag == 1 && lam[type] > 0.0)) {
      const double dUs = -(da * wrap_pi(alpha_a - st[S_AA_PREV]) + db * wrap_pi(alpha_b - st[S_AB_PREV]));
      double Sc = st[S_SC];
      double Tc = 0.0;
      if (gap < 0.0) {
        Tc = kn[type] * gap;
        ebond += 0.5 * Tc * gap;
        if (flag >= 2) {
          Tc += gn[type] * vn;
          if (Tc > 0.0) Tc = 0.0;
        }
        Sc += ks[type] * dUs;
        const double lim = mu[type] * fabs(Tc);
        if (Sc > lim) Sc = lim;
        else if (Sc < -lim) Sc = -lim;
      } else {
        Sc = 0.0;
      }
      if (ks[type] > 0.0) ebond += 0.5 * Sc * Sc / ks[type];
      T += Tc;
      S += Sc;
      st[S_SC] = Sc;
      st[S_AA_PREV] = alpha_a;
      st[S_AB_PREV] = alpha_b;
      changed = true;
    }
    if (changed && sp >= 0 && q < nlocal) {
      sq = find_slot(q, tag[p], slot_cache[2 * n + 1]);
      if (sq >= 0) memcpy(&state[q][sq * NS], st, NS * sizeof(double));
    }

    // forces: on a, +T n + S (L0/L) t, t = (-uy, ux); on b the opposite
    const double Sf = S * L0 * invL;
    const double fx = T * ux - Sf * uy;
    const double fy = T * uy + Sf * ux;
    if (newton_bond || a < nlocal) {
      f[a][0] += fx; f[a][1] += fy;
      torque[a][2] += da * S + M;
    }
    if (newton_bond || b < nlocal) {
      f[b][0] -= fx; f[b][1] -= fy;
      torque[b][2] += db * S - M;
    }
    if (evflag) ev_tally_xyz(a, b, nlocal, newton_bond, ebond, fx, fy, 0.0, -rx, -ry, 0.0);
  }

  if (!brk.empty() && breaks_fd >= 0) {
    if (::write(breaks_fd, brk.data(), brk.size()) < 0)
      error->warning(FLERR, "bond_style hmadem/pfc: could not write to {}", breaks_file);
  }
}

/* ------------------------------------------------------------------------- */

void BondHmademPFC::write_restart(FILE *fp)
{
  write_restart_settings(fp);
  const int n = atom->nbondtypes + 1;
  double *arrs[] = {kn, ks, sn, ss, mu, lam, kpn, kps, spt, tpo, gn, gs, gr};
  for (auto p : arrs) fwrite(&p[1], sizeof(double), n - 1, fp);
}

void BondHmademPFC::read_restart(FILE *fp)
{
  read_restart_settings(fp);
  allocate();
  const int n = atom->nbondtypes + 1;
  double *arrs[] = {kn, ks, sn, ss, mu, lam, kpn, kps, spt, tpo, gn, gs, gr};
  for (auto p : arrs) {
    if (comm->me == 0) utils::sfread(FLERR, &p[1], sizeof(double), n - 1, fp, nullptr, error);
    MPI_Bcast(&p[1], n - 1, MPI_DOUBLE, 0, world);
  }
  for (int i = 1; i < n; i++) setflag[i] = 1;
}

void BondHmademPFC::write_restart_settings(FILE *fp)
{
  fwrite(&thickness, sizeof(double), 1, fp);
  int len = (int) breaks_file.size();
  fwrite(&len, sizeof(int), 1, fp);
  if (len) fwrite(breaks_file.data(), 1, len, fp);
}

void BondHmademPFC::read_restart_settings(FILE *fp)
{
  int len = 0;
  if (comm->me == 0) {
    utils::sfread(FLERR, &thickness, sizeof(double), 1, fp, nullptr, error);
    utils::sfread(FLERR, &len, sizeof(int), 1, fp, nullptr, error);
  }
  MPI_Bcast(&thickness, 1, MPI_DOUBLE, 0, world);
  MPI_Bcast(&len, 1, MPI_INT, 0, world);
  std::vector<char> buf(len + 1, 0);
  if (comm->me == 0 && len) utils::sfread(FLERR, buf.data(), 1, len, fp, nullptr, error);
  MPI_Bcast(buf.data(), len, MPI_CHAR, 0, world);
  breaks_file = std::string(buf.data(), len);
  open_breaks();
}

/* ------------------------------------------------------------------------- */

// for compute bond/local: energy 0, fforce = normal force / r of the intact bond's
// springs (no shear, no moment); svector[0] = state flag (0 new, 1 intact, 2/3/4
// broken in tension/shear/bending)
double BondHmademPFC::single(int type, double rsq, int i, int j, double &fforce)
{
  fforce = 0.0;
  svector[0] = 0.0;
  if (istate < 0) return 0.0;
  int p = (i < atom->nlocal) ? i : j;
  int q = (p == i) ? j : i;
  if (p >= atom->nlocal) return 0.0;
  int cache = -1;
  const int s = find_slot(p, atom->tag[q], cache);
  if (s < 0) return 0.0;
  double *st = &atom->darray[istate][p][s * NS];
  svector[0] = st[S_FLAG];
  if (st[S_FLAG] != 1.0) return 0.0;
  const double r = sqrt(rsq);
  const double Un = r - st[S_L0];
  double k = kn[type];
  if (lam[type] > 0.0) {
    const double Rp = lam[type] * std::min(atom->radius[i], atom->radius[j]);
    k = kpn[type] * 2.0 * Rp * thickness;
  }
  fforce = -k * Un / r;
  return 0.5 * k * Un * Un;
}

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
    int flag, cols;
    const int idx = atom->find_custom(STATE_NAME, flag, cols);
    const int newton_bond = force->newton_bond;
    for (int i = 0; i < atom->nlocal; i++) {
      for (int m = 0; m < atom->num_bond[i]; m++) {
        const int type = atom->bond_type[i][m];
        if (type <= 0 || type > atom->nbondtypes) continue;
        if (!newton_bond && atom->tag[i] > atom->bond_atom[i][m]) continue;
        int k = 0;
        if (idx >= 0 && flag == 1 && cols >= (m + 1) * NS) {
          const int fl = (int) atom->darray[idx][i][m * NS + S_FLAG];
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

extern "C" __attribute__((visibility("default"))) void lammpsplugin_init(void *lmp, void *handle, void *regfunc)
{
  lammpsplugin_t plugin;
  auto register_plugin = (lammpsplugin_regfunc) regfunc;
  plugin.version = static_cast<LAMMPS *>(lmp)->version;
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
}
