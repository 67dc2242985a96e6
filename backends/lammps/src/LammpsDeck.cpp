#include "granular/lammps/LammpsDeck.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "granular/lammps/LammpsModel.hpp"
#include "granular/schema/NumberText.hpp"

namespace granular::lammps {

Deck settleDeck(const engine::SceneSpec& s, const DeckOptions& o) {
  const engine::SettleSpec& rule = s.settle;
  Deck deck;
  // the engine samples the kinetic energy every keEvery steps and opens a window every
  // windowSteps: one `run` is the largest step count that lands on both
  const std::int64_t keEvery = std::clamp<std::int64_t>(rule.holdSteps / 10, 1, 100);
  deck.checkEvery = std::gcd(keEvery, rule.windowSteps);
  deck.stepsMax = static_cast<std::int64_t>(std::ceil(rule.maxTime / s.dt - 1e-9));
  const std::int64_t progressEvery =
      (std::max<std::int64_t>(o.progressEvery, 1) + deck.checkEvery - 1) / deck.checkEvery *
      deck.checkEvery;
  const bool cylinder = s.scene == schema::SceneKind::Cylinder;
  const std::string radius = schema::formatNumber(kParticleRadius);
  const std::string wallRadius = schema::formatNumber(0.5 * s.cylinderDiameter);
  const double weight = s.gravity > 0.0 ? s.gravity : 1.0;  // m g d with m = d = 1
  const auto n = [](double v) { return schema::formatNumber(v); };

  std::ostringstream in;
  in << "# granular pour on LAMMPS: written by granular-worker, do not edit\n"
     << "echo none\nunits lj\natom_style sphere\n"
     << "boundary " << (cylinder ? "f f f" : "p p f") << "\nprocessors * * 1\n"
     << "comm_modify vel yes\n"
     << "read_data " << DeckFiles::kInitial << '\n'
     << "group mobile type 1\n"
     << (o.hasFrozen ? "group frozen type 2\n" : "")
     << lammpsModelCommands(s, o.hasFrozen, true)
     // what the checks read; each is in the thermo line, so it is current after every run
     << "compute ket mobile ke\ncompute ker mobile erotate/sphere\n"
     << "variable ketotal equal c_ket+c_ker\n"
     << "variable keper equal v_ketotal/(" << o.mobileCount << "*" << n(weight)
     << ")\n"
     // the energy criterion's potential energy m g z of the mobile particles (the base at z = 0)
     << "variable mz atom mass*z\ncompute mzsum mobile reduce sum v_mz\n"
     << "variable pe equal c_mzsum*" << n(weight) << "\n"
     << "compute pd all pair/local dist\ncompute dmin all reduce min c_pd\n"
     << "compute zmin mobile reduce min z\n"
     << "variable ovpair equal " << n(2.0 * kParticleRadius) << "-c_dmin\n"
     << "variable ovbase equal " << radius << "-c_zmin\n";
  if (cylinder) {
    in << "variable rho atom sqrt(x*x+y*y)\ncompute rhomax mobile reduce max v_rho\n"
       << "variable ovside equal c_rhomax+" << radius << "-" << wallRadius << '\n'
       << "variable ovwall equal (v_ovbase>v_ovside)*v_ovbase+(v_ovbase<=v_ovside)*v_ovside\n";
  } else {
    in << "variable ovwall equal v_ovbase\n";
  }
  in << "variable overlap equal (v_ovpair>v_ovwall)*v_ovpair+(v_ovpair<=v_ovwall)*v_ovwall\n"
     // the contacts of every mobile particle (pairs and walls) for the structural criterion
     << "compute cn all contact/atom\n"
     << "variable ncon atom c_cn+(z<" << radius << ")"
     << (cylinder ? "+(v_rho+" + radius + ">" + wallRadius + ")" : std::string()) << '\n'
     << "variable idcon atom v_ncon*id\n"
     << "compute csum mobile reduce sum v_ncon\ncompute cid mobile reduce sum v_idcon\n"
     // displacements over a window: a new compute (new id) at every window start
     << "variable wid equal 0\ncompute disp0 mobile displace/atom\n"
     << "compute dmax0 mobile reduce max c_disp0[4]\nvariable dmaxnow equal c_dmax0\n"
     << "thermo_style custom step v_keper v_overlap v_pe\nthermo 0\n"
     // settle state: below = step since which the kinetic energy stayed below ke_ratio (-1: not)
     << "variable below equal -1\nvariable pebelow equal -1\nvariable wmax equal 0\n"
     << "variable hasref equal 0\n"
     << "variable refn equal -1\nvariable refid equal -1\n"
     << "variable pre string yes\nvariable criterion string running\n"
     << "variable stepsmax equal " << deck.stepsMax << '\n'
     << "label granular_loop\n"
     << "variable left equal $(v_stepsmax-step)\n"
     << "variable chunk equal $((v_left<" << deck.checkEvery
     << ")*v_left+(v_left>=" << deck.checkEvery << ")*" << deck.checkEvery << ")\n"
     << "run ${chunk} pre ${pre} post no\n"
     << "variable pre string no\n"
     // guards: NaN or kinetic energy above the bound; overlap above the bound
     << "if \"$(v_ketotal<=" << n(o.energyBound) << ") == 0\" then "
     << "\"print 'GRANULAR_FAIL code=energy step=$(step) ke=$(v_ketotal) bound=" << n(o.energyBound)
     << "'\" \"jump SELF granular_failed\"\n"
     << "if \"$(v_overlap) > " << n(s.overlapBound) << "\" then "
     << "\"print 'GRANULAR_FAIL code=overlap step=$(step) overlap=$(v_overlap) bound="
     << n(s.overlapBound)
     << "'\" \"jump SELF granular_failed\"\n"
     // kinetic criterion, sampled every keEvery steps
     << "if \"$(step%" << keEvery << ") != 0\" then \"jump SELF granular_after_kinetic\"\n"
     << "variable isbelow equal $(v_keper<" << n(rule.keRatio) << ")\n"
     << "variable below equal $(v_isbelow*((v_below<0)*step+(v_below>=0)*v_below)-(1-v_isbelow))\n"
     << "variable wmax equal $((v_keper>v_wmax)*v_keper+(v_keper<=v_wmax)*v_wmax)\n"
     << "if \"${below} >= 0 && $(step-v_below) >= " << rule.holdSteps
     << "\" then \"variable criterion string kinetic\" \"jump SELF granular_finish\"\n"
     // energy criterion, on the same samples: the kinetic energy below pe_ratio of the potential
     << "variable peis equal $(v_ketotal<" << n(rule.peRatio) << "*v_pe)\n"
     << "variable pebelow equal "
        "$(v_peis*((v_pebelow<0)*step+(v_pebelow>=0)*v_pebelow)-(1-v_peis))\n"
     << "if \"${pebelow} >= 0 && $(step-v_pebelow) >= " << rule.peHoldSteps
     << "\" then \"variable criterion string energy\" \"jump SELF granular_finish\"\n"
     << "label granular_after_kinetic\n"
     // structural criterion at the end of every window
     << "if \"$(step%" << rule.windowSteps << ") != 0\" then \"jump SELF granular_after_window\"\n"
     << "thermo_style custom step v_keper v_overlap v_pe v_dmaxnow c_csum c_cid\n"
     << "run 0 post no\n"
     << "if \"${hasref} == 1 && ${dmaxnow} < " << n(rule.maxDisplacement)
     << " && $(c_csum) == ${refn} && $(c_cid) == ${refid} && ${wmax} < "
     << n(rule.structuralKeRatio)
     << " && $(c_csum) > 0\" then \"variable criterion string structural\"\n"
     << "variable refn equal $(c_csum:%.17g)\nvariable refid equal $(c_cid:%.17g)\n"
     << "uncompute dmax${wid}\nuncompute disp${wid}\nvariable wid equal $(v_wid+1)\n"
     << "compute disp${wid} mobile displace/atom\n"
     << "compute dmax${wid} mobile reduce max c_disp${wid}[4]\n"
     << "variable dmaxnow equal c_dmax${wid}\n"
     << "variable hasref equal 1\nvariable wmax equal 0\n"
     << "thermo_style custom step v_keper v_overlap v_pe\nvariable pre string yes\n"
     << "if \"${criterion} == structural\" then \"jump SELF granular_finish\"\n"
     << "label granular_after_window\n"
     << "if \"$(step%" << progressEvery << ") == 0\" then "
     << "\"print 'GRANULAR_PROGRESS step=$(step) ke=$(v_keper:%.10g)'\"\n"
     << "if \"$(step) >= ${stepsmax}\" then \"variable criterion string time_limit\" "
     << "\"jump SELF granular_finish\"\n"
     << "jump SELF granular_loop\n"
     // the final state: `run 0` re-communicates the ghost atoms' velocities (half-step ones at
     // the end of a step) and evaluates every contact without advancing its spring
     << "label granular_finish\n"
     << "print 'GRANULAR_END criterion=${criterion} step=$(step)'\n"
     << "compute pl all pair/local dist force p1 p2 p3\n"
     << "compute pr all property/local patom1 patom2\n"
     << "dump pairs all local 1 " << DeckFiles::kPairs
     << " c_pr[1] c_pr[2] c_pl[1] c_pl[2] c_pl[3] c_pl[4] c_pl[5]\n"
     << "dump_modify pairs format float %.17g\n"
     << "dump walls mobile custom 1 " << DeckFiles::kWalls
     << " id f_floor[1] f_floor[2] f_floor[3] f_floor[4]"
     << (cylinder ? " f_side[1] f_side[2] f_side[3] f_side[4]" : "") << '\n'
     << "dump_modify walls format float %.17g sort id\n"
     << "thermo_style custom step v_keper v_overlap v_pe\n"
     << "run 0\nundump pairs\nundump walls\n"
     << "write_data " << DeckFiles::kFinal << " nocoeff\n"
     << "print 'GRANULAR_WRITTEN step=$(step)'\n"
     << "jump SELF granular_end\n"
     << "label granular_failed\n"
     << "print 'GRANULAR_END criterion=failed step=$(step)'\n"
     << "label granular_end\n";
  deck.text = in.str();
  return deck;
}

}  // namespace granular::lammps
