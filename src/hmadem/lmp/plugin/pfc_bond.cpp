/* hmadem: bond_style hmadem/pfc, the bond style's methods (declarations, equations
   and the state layout: pfc_bond.h; docs/pfc-bond.md). */

#include "pfc_bond.h"

#include <fcntl.h>
#include <unistd.h>

namespace LAMMPS_NS {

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
  cache_ncalls = -1;
  cache_n = 0;
  cache_list = nullptr;
  cache_dirty = true;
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
  fast_type.assign(atom->nbondtypes + 1, 0);
  for (int i = 1; i <= atom->nbondtypes; i++) fast_type[i] = (lam[i] == 0.0 && !damped[i]) ? 1 : 0;

  ncols = NS * atom->bond_per_atom;
  Fix *fix = modify->get_fix_by_id(STATE_FIX_ID);
  if (!fix) {
    modify->add_fix(fmt::format("{} all property/atom d2_{} {} ghost no", STATE_FIX_ID, STATE_NAME,
                                ncols));
  }
  find_state();
  cache_dirty = true;    // a new run: the bonds or their slots may have changed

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

// the slot of atom i that holds its bond with the atom of ID partner, or -1
int BondHmademPFC::slot_of(int i, tagint partner) const
{
  const tagint *ba = atom->bond_atom[i];
  const int nb = atom->num_bond[i];
  for (int m = 0; m < nb; m++)
    if (ba[m] == partner) return m;
  return -1;
}

/* ---------------------------------------------------------------------------
   The bond-list-order copy of the state. The per-atom slots stay the state of
   record (they migrate, go into restarts, feed the breaks compute and single()):
   every change made here is written through to them at once, so nothing needs
   writing back before atoms migrate. The copy is dropped whenever the bond list
   may have changed (a neighbour-list build, a new run) and each entry is filled
   again from the slots when its bond is next computed.
--------------------------------------------------------------------------- */

void BondHmademPFC::refresh_cache()
{
  const int nb = neighbor->nbondlist;
  if (!cache_dirty && neighbor->ncalls == cache_ncalls && nb == cache_n &&
      neighbor->bondlist == cache_list)
    return;
  if ((int) hot.size() < nb) {
    hot.resize(nb + nb / 8 + 64);
    cold.resize(hot.size());
  }
  for (int n = 0; n < nb; n++) hot[n].p = -1;    // filled on first use
  cache_ncalls = neighbor->ncalls;
  cache_n = nb;
  cache_list = neighbor->bondlist;
  cache_dirty = false;
}

// fill entry n for the bond-list pair (p, q) from the slot the state is read from:
// p's when p is local and holds the bond, else q's (as the slots are kept equal)
void BondHmademPFC::fill_entry(int n, int p, int q)
{
  BondHot &h = hot[n];
  BondCold &c = cold[n];
  const tagint *tag = atom->tag;
  const int nlocal = atom->nlocal;
  h.p = p;
  h.q = q;
  h.swap = (tag[p] > tag[q]) ? 1 : 0;
  const int sp = (p < nlocal) ? slot_of(p, tag[q]) : -1;
  const int sq = (q < nlocal) ? slot_of(q, tag[p]) : -1;
  c.i2 = c.s2 = -1;
  if (sp >= 0) {
    c.i1 = p; c.s1 = sp;
    if (sq >= 0) { c.i2 = q; c.s2 = sq; }
  } else if (sq >= 0) {
    c.i1 = q; c.s1 = sq;
  } else {
    h.flag = -1;    // no local atom holds this bond: nothing to compute here
    return;
  }
  const double *st = &atom->darray[istate][c.i1][c.s1 * NS];
  const double partner = (double) (tag[p] + tag[q]);    // ID sum: the same in both slots
  if (st[S_FLAG] == 0.0 || st[S_PARTNER] != partner) {
    h.flag = 0;    // new bond (or its slot changed partner): set up when computed
    return;
  }
  h.flag = (int) st[S_FLAG];
  h.l0 = st[S_L0];
  h.ca_re = st[S_CA_RE]; h.ca_im = st[S_CA_IM];
  h.cb_re = st[S_CB_RE]; h.cb_im = st[S_CB_IM];
  h.da = st[S_DA];
  c.lc = st[S_LC]; c.sc = st[S_SC];
  c.aa_prev = st[S_AA_PREV]; c.ab_prev = st[S_AB_PREV];
  c.rmin = st[S_RMIN];
}

// write entry n through to its slots: the whole state (all) or only what a step
// changes (flag, contact shear force, last rotations)
void BondHmademPFC::store_entry(int n, bool all)
{
  const BondHot &h = hot[n];
  const BondCold &c = cold[n];
  double **state = atom->darray[istate];
  for (int k = 0; k < 2; k++) {
    const int i = k ? c.i2 : c.i1;
    if (i < 0) break;
    double *st = &state[i][(k ? c.s2 : c.s1) * NS];
    st[S_FLAG] = (double) h.flag;
    st[S_SC] = c.sc;
    st[S_AA_PREV] = c.aa_prev;
    st[S_AB_PREV] = c.ab_prev;
    if (!all) continue;
    st[S_PARTNER] = (double) (atom->tag[h.p] + atom->tag[h.q]);
    st[S_L0] = h.l0;
    st[S_CA_RE] = h.ca_re; st[S_CA_IM] = h.ca_im;
    st[S_CB_RE] = h.cb_re; st[S_CB_IM] = h.cb_im;
    st[S_DA] = h.da;
    st[S_RMIN] = c.rmin;
    st[S_LC] = c.lc;
  }
}

/* ------------------------------------------------------------------------- */

// the intact bond's own law (contact bond or parallel beam); sets o.mode on a break
HMADEM_INLINE void BondHmademPFC::intact_law(int type, const Kin &k, BondCold &c, Out &o) const
{
  if (lam[type] == 0.0) {
    // contact bond
    double T = kn[type] * k.Un;
    double S = ks[type] * k.Us;
    o.e = 0.5 * (T * k.Un + S * k.Us);
    const bool bt = (sn[type] > 0.0 && T >= sn[type]);
    const bool bs = (ss[type] > 0.0 && fabs(S) >= ss[type]);
    if (bt || bs) {
      if (bt && bs)
        o.mode = (T / sn[type] >= fabs(S) / ss[type]) ? MODE_TENSION : MODE_SHEAR;
      else
        o.mode = bt ? MODE_TENSION : MODE_SHEAR;
      o.bT = T; o.bS = S; o.bM = 0.0;
      c.sc = S;    // carried over to the frictional contact
      c.aa_prev = k.alpha_a;
      c.ab_prev = k.alpha_b;
      o.e = 0.0;    // from here on: the frictional contact alone
    } else {
      o.T = T + gn[type] * k.vn;
      o.S = S + gs[type] * k.vs;
      o.M = gr[type] * k.wrel;
    }
    return;
  }
  // parallel bond: beam + frictional compression-only contact
  const double Rp = lam[type] * c.rmin;
  const double A = 2.0 * Rp * thickness;
  const double I = 2.0 * Rp * Rp * Rp * thickness / 3.0;
  const double Tp = kpn[type] * A * k.Un;
  const double Sp = kps[type] * A * k.Us;
  const double Mp = kpn[type] * I * k.dth;
  const double sig_n = Tp / A, sig_m = fabs(Mp) * Rp / I;
  const double tau = fabs(Sp) / A;
  const bool bt = (spt[type] > 0.0 && sig_n + sig_m >= spt[type]);
  const bool bs = (tpo[type] > 0.0 && tau >= tpo[type]);
  if (bt || bs) {
    if (bt && bs)
      o.mode = ((sig_n + sig_m) / spt[type] >= tau / tpo[type])
          ? (sig_m > sig_n ? MODE_BENDING : MODE_TENSION)
          : MODE_SHEAR;
    else if (bt)
      o.mode = (sig_m > sig_n) ? MODE_BENDING : MODE_TENSION;
    else
      o.mode = MODE_SHEAR;
    o.bT = Tp; o.bS = Sp; o.bM = Mp;
  } else {
    o.T = Tp + gn[type] * k.vn;
    o.S = Sp + gs[type] * k.vs;
    o.M = Mp + gr[type] * k.wrel;
    o.e = 0.5 * (Tp * k.Un + Sp * k.Us + Mp * k.dth);
  }
}

// the frictional contact: beside an intact parallel bond, or what is left after a break
HMADEM_INLINE void BondHmademPFC::contact_law(int type, int flag, const Kin &k, BondCold &c, Out &o) const
{
  const double dUs = -(k.da * wrap_pi(k.alpha_a - c.aa_prev) + k.db * wrap_pi(k.alpha_b - c.ab_prev));
  const double gap = k.L - c.lc;
  double Sc = c.sc;
  double Tc = 0.0;
  if (gap < 0.0) {
    Tc = kn[type] * gap;
    o.e += 0.5 * Tc * gap;
    if (flag >= 2) {
      Tc += gn[type] * k.vn;
      if (Tc > 0.0) Tc = 0.0;
    }
    Sc += ks[type] * dUs;
    const double lim = mu[type] * fabs(Tc);
    if (Sc > lim) Sc = lim;
    else if (Sc < -lim) Sc = -lim;
  } else {
    Sc = 0.0;
  }
  if (ks[type] > 0.0) o.e += 0.5 * Sc * Sc / ks[type];
  o.T += Tc;
  o.S += Sc;
  c.sc = Sc;
  c.aa_prev = k.alpha_a;
  c.ab_prev = k.alpha_b;
}

// a new bond: its references from the current configuration
void BondHmademPFC::init_entry(int n, int a, int b, double L, double pa_re, double pa_im,
                               double pb_re, double pb_im)
{
  BondHot &h = hot[n];
  BondCold &c = cold[n];
  const double Ra = atom->radius[a], Rb = atom->radius[b];
  h.flag = 1;
  h.l0 = L;
  h.ca_re = pa_re; h.ca_im = -pa_im;
  h.cb_re = pb_re; h.cb_im = -pb_im;
  h.da = L * Ra / (Ra + Rb);
  c.sc = 0.0;
  c.aa_prev = 0.0; c.ab_prev = 0.0;
  c.rmin = std::min(Ra, Rb);
  c.lc = std::min(L, Ra + Rb);    // touching, or L0 if created overlapping
}

void BondHmademPFC::record_break(std::string &brk, int type, int a, int b, int mode, double bT,
                                 double bS, double bM)
{
  double **x = atom->x;
  brk += fmt::format("{} {} {} {} {} {:.9g} {:.9g} {:.9g} {:.9g} {:.9g}\n", update->ntimestep, type,
                     atom->tag[a], atom->tag[b], MODE_NAMES[mode], 0.5 * (x[a][0] + x[b][0]),
                     0.5 * (x[a][1] + x[b][1]), bT, bS, bM);
}

/* ------------------------------------------------------------------------- */

// any bond but an intact, undamped contact bond far from breaking: a new bond, a break,
// a parallel bond, a broken bond's contact, dashpots. Returns the forces T, S, the moment
// M and the energy e of bond n between a (lower ID) and b, given its geometry g.
__attribute__((noinline)) void BondHmademPFC::general_bond(int n, int type, int a, int b, const Geo &g,
                                                          Out &o, std::string &brk)
{
  BondHot &h = hot[n];
  BondCold &c = cold[n];
  Kin k;
  k.L = g.L;
  k.pa_re = g.pa_re; k.pa_im = g.pa_im;
  k.pb_re = g.pb_re; k.pb_im = g.pb_im;
  int wr = 0;    // what to write through to the slots: 0 nothing, 1 the step's changes, 2 all
  if (h.flag == 0) {
    init_entry(n, a, b, k.L, k.pa_re, k.pa_im, k.pb_re, k.pb_im);
    wr = 2;
  }
  const double L0 = h.l0;
  // exp(i alpha) = exp(i (theta - phi)) * exp(-i (theta0 - phi0))
  const double ea_re = k.pa_re * h.ca_re - k.pa_im * h.ca_im;
  const double ea_im = k.pa_re * h.ca_im + k.pa_im * h.ca_re;
  const double eb_re = k.pb_re * h.cb_re - k.pb_im * h.cb_im;
  const double eb_im = k.pb_re * h.cb_im + k.pb_im * h.cb_re;
  angles_of(ea_im, ea_re, eb_im, eb_re, k.alpha_a, k.alpha_b);
  k.da = h.da;
  k.db = L0 - k.da;
  k.Un = k.L - L0;
  k.Us = -(k.da * k.alpha_a + k.db * k.alpha_b);
  k.dth = k.alpha_b - k.alpha_a;

  // relative velocities: normal, shear at the contact point (dUs/dt), spin; read
  // only when a dashpot of this type needs them
  k.vn = k.vs = k.wrel = 0.0;
  if (damped[type]) {
    double **v = atom->v, **omega = atom->omega;
    const double dvx = v[b][0] - v[a][0], dvy = v[b][1] - v[a][1];
    k.vn = dvx * g.ux + dvy * g.uy;
    const double dphidt = (-dvx * g.uy + dvy * g.ux) * g.invL;
    const double wa = omega[a][2], wb = omega[b][2];
    k.vs = L0 * dphidt - k.da * wa - k.db * wb;
    k.wrel = wb - wa;
  }

  int flag = h.flag;
  if (flag == 1) {
    intact_law(type, k, c, o);
    if (o.mode >= 0) {
      flag = h.flag = 2 + o.mode;
      wr = std::max(wr, 1);
      if (force->newton_bond || a < atom->nlocal) record_break(brk, type, a, b, o.mode, o.bT, o.bS, o.bM);
    }
  }
  if (flag >= 2 || (flag == 1 && lam[type] > 0.0)) {
    contact_law(type, flag, k, c, o);
    wr = std::max(wr, 1);
  }
  if (wr) store_entry(n, wr == 2);
}

void BondHmademPFC::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);
  if (istate < 0) find_state();
  const int nbondlist = neighbor->nbondlist;
  if (nbondlist <= 0) return;
  refresh_cache();
  // LAMMPS's per-atom and bond-list 2d arrays are contiguous: row i at [0] + i * width
  const double *const x = atom->x[0];
  double *const f = atom->f[0];
  double *const torque = atom->torque[0];
  const double *const quat = atom->quat[0];
  const int *const bondlist = neighbor->bondlist[0];
  const int nlocal = atom->nlocal, newton_bond = force->newton_bond;
  const char *const fast = fast_type.data();
  const int ev = evflag;
  std::string brk;

  const int PF = 8;    // prefetch distance (bonds): the partner's data is a random access
  for (int n = 0; n < nbondlist; n++) {
    if (n + PF < nbondlist) {
      const int jn = bondlist[3 * (n + PF) + 1];
      __builtin_prefetch(x + 3 * jn, 0, 1);
      __builtin_prefetch(quat + 4 * jn, 0, 1);
      __builtin_prefetch(f + 3 * jn, 1, 1);
      __builtin_prefetch(torque + 3 * jn, 1, 1);
      if (n + 4 * PF < nbondlist) __builtin_prefetch(&hot[n + 4 * PF], 0, 0);
    }
    const int *bl = bondlist + 3 * n;
    const int type = bl[2];
    if (type <= 0) continue;
    BondHot &h = hot[n];
    if (h.p != bl[0] || h.q != bl[1]) fill_entry(n, bl[0], bl[1]);
    if (h.flag < 0) continue;
    // the physics is written for a = lower atom ID, b = higher (the same on every rank)
    const int a = h.swap ? h.q : h.p, b = h.swap ? h.p : h.q;

    const double rx = x[3 * b] - x[3 * a], ry = x[3 * b + 1] - x[3 * a + 1];
    const double L = sqrt(rx * rx + ry * ry);
    const double invL = 1.0 / L;
    const double ux = rx * invL, uy = ry * invL;    // n = exp(i phi)
    const double *qa = quat + 4 * a, *qb = quat + 4 * b;
    // exp(i theta) from a unit quaternion of a rotation about z: (q0^2 - q3^2, 2 q0 q3)
    // (fix nve/bpm/sphere keeps it normalised, and q1 = q2 = 0 in 2d)
    const double za_re = qa[0] * qa[0] - qa[3] * qa[3], za_im = 2.0 * qa[0] * qa[3];
    const double zb_re = qb[0] * qb[0] - qb[3] * qb[3], zb_im = 2.0 * qb[0] * qb[3];
    // z * conj(n): exp(i (theta - phi))
    const double pa_re = za_re * ux + za_im * uy, pa_im = za_im * ux - za_re * uy;
    const double pb_re = zb_re * ux + zb_im * uy, pb_im = zb_im * ux - zb_re * uy;

    Out o;
    double da = h.da, db = h.l0 - h.da;
    bool done = false;
    if (h.flag == 1 && fast[type]) {
      // the common case: an intact undamped contact bond (intact_law's equations)
      const double ea_re = pa_re * h.ca_re - pa_im * h.ca_im;
      const double ea_im = pa_re * h.ca_im + pa_im * h.ca_re;
      const double eb_re = pb_re * h.cb_re - pb_im * h.cb_im;
      const double eb_im = pb_re * h.cb_im + pb_im * h.cb_re;
      double alpha_a, alpha_b;
      angles_of(ea_im, ea_re, eb_im, eb_re, alpha_a, alpha_b);
      const double Un = L - h.l0;
      const double Us = -(da * alpha_a + db * alpha_b);
      const double T = kn[type] * Un, S = ks[type] * Us;
      if (!((sn[type] > 0.0 && T >= sn[type]) || (ss[type] > 0.0 && fabs(S) >= ss[type]))) {
        o.T = T + 0.0;    // + the zero dashpot terms, as intact_law adds them
        o.S = S + 0.0;
        o.M = 0.0;
        if (ev) o.e = 0.5 * (T * Un + S * Us);
        done = true;
      }
    }
    if (!done) {    // any other bond, or a break: the general code
      const Geo g = {L, invL, ux, uy, pa_re, pa_im, pb_re, pb_im};
      general_bond(n, type, a, b, g, o, brk);
      da = h.da;
      db = h.l0 - h.da;
    }

    // forces: on a, +T n + S (L0/L) t, t = (-uy, ux); on b the opposite
    const double Sf = o.S * h.l0 * invL;
    const double fx = o.T * ux - Sf * uy;
    const double fy = o.T * uy + Sf * ux;
    if (newton_bond || a < nlocal) {
      f[3 * a] += fx; f[3 * a + 1] += fy;
      torque[3 * a + 2] += da * o.S + o.M;
    }
    if (newton_bond || b < nlocal) {
      f[3 * b] -= fx; f[3 * b + 1] -= fy;
      torque[3 * b + 2] += db * o.S - o.M;
    }
    if (ev) ev_tally_xyz(a, b, nlocal, newton_bond, o.e, fx, fy, 0.0, -rx, -ry, 0.0);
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
  const int s = slot_of(p, atom->tag[q]);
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

}    // namespace LAMMPS_NS
