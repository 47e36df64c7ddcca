// Eddy-current transient of geometries/prototype.toml, plate held: axisymmetric A_phi (x = r,
// y = z, SI units) with sigma dA/dt in the steel and the aluminium shaft, a stranded coil
// (N = 252 turns, uniform N i / S) and the voltage step V through R closed by the circuit
// equation R i + d lambda/dt = V solved with A (one monolithic system).
//   getdp tr.pro -msh m.msh -setnumber Tend 5e-3 -setnumber RelTol 1e-5 -solve Tr
// (one line per accepted step in out_i.txt, out_lambda.txt, out_fz.txt: step, time, value)
// Unknowns: A = A_phi as a nodal scalar (P2: BF_Node + BF_Node_2E), A = 0 on the axis and the
// outer boundary; the coil current I as one global dof (BF_Region on the coil). The
// cylindrical curl is written out, B = (-dA/dz, dA/dr + A/r), on a planar Jacobian with r
// explicit (as validation/fem/getdp/axi.pro, whose all-air closed-form check covers it).
// Weak form per radian:
//   int sigma dA/dt A' r + int nu B(A).B(A') r - int (N/S) I A' r = 0
//   int_coil [ (R/S) I + (2 pi N/S) r dA/dt - V/S ] I' = 0   (= R I + d lambda/dt - V)
// Newton with the exact tangent of nu(|B|^2) (bh.pro), Gear_2 (BDF2) adaptive time steps
// landing on the comparison times; force on the plate and shaft by the eggshell Maxwell stress
// in the air (s = 1 on plate and shaft, 0 on stator, coil and outer boundary).
DefineConstant[ Nturns = 252, Volt = 5.0, Rtot = 5.0/0.145, Tend = 5e-3, RelTol = 1e-5,
                Dt0 = 1e-13, DtMax = 2e-4, P = 2 ];

Group {
  Air = Region[1]; Shaft = Region[2]; Yoke = Region[3]; Bobbin = Region[4]; Coil = Region[5];
  Plate = Region[6]; Outer = Region[10]; Axis = Region[11];
  Steel = Region[{Yoke, Bobbin, Plate}];
  Cond = Region[{Yoke, Bobbin, Plate, Shaft}];
  Vol = Region[{Air, Shaft, Yoke, Bobbin, Coil, Plate}];
}

Include "bh.pro";   // list BB_NU = {b^2_0, nu_0, b^2_1, nu_1, ...}

Function {
  mu0 = 4*Pi*1e-7; nu0 = 1/mu0;
  Scoil = (6.15e-3 - 2.75e-3)*(3.05e-3 - 0.85e-3);
  sigma[Region[{Yoke, Bobbin, Plate}]] = 1/1.59e-7;
  sigma[Shaft] = 1/5.9e-8;
  // $1 = {d A} (gradient), $2 = {A}
  Bf[] = Vector[-CompY[$1], CompX[$1] + $2/X[], 0];
  cf[] = Vector[CompX[$1] + $2/X[], CompY[$1], 0];     // R^T B
  df[] = (CompX[$1] + $2/X[])/X[];                      // B_z / r
  nu[Region[{Air, Shaft, Coil}]] = nu0;
  nu[Steel] = InterpolationLinear[SquNorm[$1]]{List[BB_NU]};
  dnu[Steel] = dInterpolationLinear[SquNorm[$1]]{List[BB_NU]};
  Times = {1e-6, 2e-6, 5e-6, 1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 3e-4, 5e-4, 7e-4, 1e-3, 1.5e-3,
           2e-3, 3e-3, 4e-3, 5e-3};
}

Constraint {
  { Name A0; Case { { Region Outer; Value 0; } { Region Axis; Value 0; } } }
  { Name S0; Case { { Region Plate; Value 1; } { Region Shaft; Value 1; } { Region Yoke; Value 0; }
                    { Region Bobbin; Value 0; } { Region Coil; Value 0; } { Region Outer; Value 0; } } }
}

Jacobian { { Name JPl; Case { { Region All; Jacobian Vol; } } } }
Integration {
  { Name Gs; Case { { Type Gauss; Case { { GeoElement Triangle; NumberOfPoints 7; } } } } }
}

FunctionSpace {
  { Name Ha; Type Form0;
    BasisFunction {
      { Name sn; NameOfCoef an; Function BF_Node; Support Vol; Entity NodesOf[All]; }
      If(P == 2)
      { Name sn2; NameOfCoef an2; Function BF_Node_2E; Support Vol; Entity EdgesOf[All]; }
      EndIf
    }
    Constraint {
      { NameOfCoef an; EntityType NodesOf; NameOfConstraint A0; }
      If(P == 2)
      { NameOfCoef an2; EntityType EdgesOf; NameOfConstraint A0; }
      EndIf
    }
  }
  { Name Hi; Type Scalar;   // the coil current: one dof, value 1 on the coil
    BasisFunction { { Name si; NameOfCoef ii; Function BF_Region; Support Coil; Entity Coil; } }
  }
  { Name Hs; Type Form0;
    BasisFunction { { Name ss; NameOfCoef sc; Function BF_Node; Support Vol; Entity NodesOf[All]; } }
    Constraint { { NameOfCoef sc; EntityType NodesOf; NameOfConstraint S0; } }
  }
}

Formulation {
  { Name Tr; Type FemEquation;
    Quantity { { Name A; Type Local; NameOfSpace Ha; } { Name I; Type Local; NameOfSpace Hi; } }
    Equation {
      Galerkin { [ nu[Bf[{d A}, {A}]] * X[] * Dof{d A}, {d A} ]; In Vol; Jacobian JPl; Integration Gs; }
      Galerkin { [ nu[Bf[{d A}, {A}]] * Vector[1,0,0] * Dof{d A}, {A} ]; In Vol; Jacobian JPl; Integration Gs; }
      Galerkin { [ nu[Bf[{d A}, {A}]] * Vector[1,0,0] * Dof{A}, {d A} ]; In Vol; Jacobian JPl; Integration Gs; }
      Galerkin { [ nu[Bf[{d A}, {A}]] / X[] * Dof{A}, {A} ]; In Vol; Jacobian JPl; Integration Gs; }
      Galerkin { JacNL [ 2*dnu[Bf[{d A}, {A}]] * X[] * SquDyadicProduct[cf[{d A}, {A}]] * Dof{d A}, {d A} ];
                 In Steel; Jacobian JPl; Integration Gs; }
      Galerkin { JacNL [ 2*dnu[Bf[{d A}, {A}]] * X[] * df[{d A}, {A}] * cf[{d A}, {A}] * Dof{d A}, {A} ];
                 In Steel; Jacobian JPl; Integration Gs; }
      Galerkin { JacNL [ 2*dnu[Bf[{d A}, {A}]] * X[] * df[{d A}, {A}] * cf[{d A}, {A}] * Dof{A}, {d A} ];
                 In Steel; Jacobian JPl; Integration Gs; }
      Galerkin { JacNL [ 2*dnu[Bf[{d A}, {A}]] * X[] * df[{d A}, {A}]^2 * Dof{A}, {A} ];
                 In Steel; Jacobian JPl; Integration Gs; }
      Galerkin { DtDof [ sigma[] * X[] * Dof{A}, {A} ]; In Cond; Jacobian JPl; Integration Gs; }
      Galerkin { [ -Nturns/Scoil * X[] * Dof{I}, {A} ]; In Coil; Jacobian JPl; Integration Gs; }
      // circuit: R I + d lambda/dt - V = 0, lambda = (N/S) int 2 pi r A
      Galerkin { [ Rtot/Scoil * Dof{I}, {I} ]; In Coil; Jacobian JPl; Integration Gs; }
      Galerkin { DtDof [ 2*Pi*Nturns/Scoil * X[] * Dof{A}, {I} ]; In Coil; Jacobian JPl; Integration Gs; }
      Galerkin { [ -Volt/Scoil, {I} ]; In Coil; Jacobian JPl; Integration Gs; }
    }
  }
  { Name Shell; Type FemEquation;
    Quantity { { Name s; Type Local; NameOfSpace Hs; } }
    Equation { Galerkin { [ Dof{d s}, {d s} ]; In Vol; Jacobian JPl; Integration Gs; } }
  }
  { Name Both; Type FemEquation;   // post-processing A, I and s together
    Quantity { { Name A; Type Local; NameOfSpace Ha; } { Name I; Type Local; NameOfSpace Hi; }
               { Name s; Type Local; NameOfSpace Hs; } }
    Equation { }
  }
}

Resolution {
  { Name Tr;
    System { { Name S; NameOfFormulation Shell; } { Name A; NameOfFormulation Tr; } }
    Operation {
      Generate[S]; Solve[S]; SaveSolution[S];
      InitSolution[A]; SaveSolution[A];
      TimeLoopAdaptive[0, Tend, Dt0, 1e-17, DtMax, "Gear_2", List[Times],
                       System { { A, RelTol, RelTol*1e-3, LinfNorm } } ] {
        IterativeLoopN[50, 1, System { { A, 1e-10, 1e-14, Solution LinfNorm } } ] {
          GenerateJac[A]; SolveJac[A];
        }
      }
      { SaveSolution[A]; PostOperation[Step]; }
    }
  }
}

PostProcessing {
  { Name Post; NameOfFormulation Both;
    PostQuantity {
      { Name i; Value { Integral { [ {I}/Scoil ]; In Coil; Jacobian JPl; Integration Gs; } } }
      { Name lambda; Value { Integral { [ Nturns/Scoil * 2*Pi*X[] * {A} ]; In Coil; Jacobian JPl; Integration Gs; } } }
      { Name fz; Value { Integral {
          [ -2*Pi*X[]*nu0*( CompY[Bf[{d A}, {A}]]*(Bf[{d A}, {A}]*{d s}) - 0.5*SquNorm[Bf[{d A}, {A}]]*CompY[{d s}] ) ];
          In Air; Jacobian JPl; Integration Gs; } } }
      { Name loss; Value { Integral { [ 2*Pi*X[]*sigma[]*SquNorm[Dt[{A}]] ]; In Cond; Jacobian JPl; Integration Gs; } } }
    }
  }
}

PostOperation {
  // one line per accepted step, appended as the run goes: time, then the value
  { Name Step; NameOfPostProcessing Post;
    Operation {
      Print[ i[Coil], OnGlobal, Format TimeTable, File > "out_i.txt", LastTimeStepOnly ];
      Print[ lambda[Coil], OnGlobal, Format TimeTable, File > "out_lambda.txt", LastTimeStepOnly ];
      Print[ fz[Air], OnGlobal, Format TimeTable, File > "out_fz.txt", LastTimeStepOnly ];
    }
  }
}
