// Axisymmetric magnetostatics in A_phi (x = r, y = z, SI units) for geometries/reference*.toml.
//   getdp axi.pro -msh m.msh -setnumber Icoil 0.15 -setnumber NL 0|1 -setnumber P 1|2 \
//         -solve MagSta -pos Post
// Unknown: A = A_phi as a nodal scalar (P1, or P2 with BF_Node_2E), A = 0 on the axis and on the
// outer boundary. The cylindrical curl is written out: B = (-dA/dz, dA/dr + A/r); the weak form
// int nu B(A).B(A') r dr dz = int J A' r dr dz on a planar Jacobian (the r written out), every
// integrand finite at r = 0. (GetDP's VolAxiSqu + BF_PerpendicularEdge was tried first: see README.)
// NL = 0: linear steel mu_r = MuS (reference-linear.toml); NL = 1: B-H table via nu(b^2) (bh.pro),
// Newton with the exact tangent dh/db = nu I + 2 dnu/db2 B x B.
DefineConstant[ MuS = 1000, Icoil = 0.15, NL = 0, P = 2, Nturns = 252 ];

Group {
  Air = Region[1]; Shaft = Region[2]; Stator = Region[3]; Coil = Region[4]; Plate = Region[5];
  Outer = Region[10]; Axis = Region[11];
  Steel = Region[{Stator, Plate}];
  AirLike = Region[{Air, Shaft}];   // mu0, no current (aluminium is mu0 in magnetostatics)
  Vol = Region[{Air, Shaft, Stator, Coil, Plate}];
}

If(NL == 1)
  Include "bh.pro";   // list BB_NU = {b^2_0, nu_0, b^2_1, nu_1, ...}
EndIf

Function {
  mu0 = 4*Pi*1e-7; nu0 = 1/mu0;
  Scoil = 2.6e-3*1.9e-3;
  J = Nturns*Icoil/Scoil;
  // $1 = {d A} (gradient), $2 = {A}
  Bf[] = Vector[-CompY[$1], CompX[$1] + $2/X[], 0];
  cf[] = Vector[CompX[$1] + $2/X[], CompY[$1], 0];     // R^T B
  df[] = (CompX[$1] + $2/X[])/X[];                      // B_z / r
  nu[Region[{Air, Shaft, Coil}]] = nu0;
  If(NL == 0)
    nu[Steel] = nu0/MuS;
  Else
    nu[Steel] = InterpolationLinear[SquNorm[$1]]{List[BB_NU]};
    dnu[Steel] = dInterpolationLinear[SquNorm[$1]]{List[BB_NU]};
  EndIf
}

Constraint {
  { Name A0; Case { { Region Outer; Value 0; } { Region Axis; Value 0; } } }
  // s: 1 on the plate, 0 on stator, coil and outer boundary (Laplace in the air between)
  { Name S0; Case { { Region Plate; Value 1; } { Region Stator; Value 0; } { Region Coil; Value 0; }
                    { Region Outer; Value 0; } } }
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
  { Name Hs; Type Form0;
    BasisFunction { { Name ss; NameOfCoef sc; Function BF_Node; Support Vol; Entity NodesOf[All]; } }
    Constraint { { NameOfCoef sc; EntityType NodesOf; NameOfConstraint S0; } }
  }
}

Formulation {
  { Name MagSta; Type FemEquation;
    Quantity { { Name A; Type Local; NameOfSpace Ha; } }
    Equation {
      Galerkin { [ nu[Bf[{d A}, {A}]] * X[] * Dof{d A}, {d A} ]; In Vol; Jacobian JPl; Integration Gs; }
      Galerkin { [ nu[Bf[{d A}, {A}]] * Vector[1,0,0] * Dof{d A}, {A} ]; In Vol; Jacobian JPl; Integration Gs; }
      Galerkin { [ nu[Bf[{d A}, {A}]] * Vector[1,0,0] * Dof{A}, {d A} ]; In Vol; Jacobian JPl; Integration Gs; }
      Galerkin { [ nu[Bf[{d A}, {A}]] / X[] * Dof{A}, {A} ]; In Vol; Jacobian JPl; Integration Gs; }
      If(NL == 1)
      Galerkin { JacNL [ 2*dnu[Bf[{d A}, {A}]] * X[] * SquDyadicProduct[cf[{d A}, {A}]] * Dof{d A}, {d A} ];
                 In Steel; Jacobian JPl; Integration Gs; }
      Galerkin { JacNL [ 2*dnu[Bf[{d A}, {A}]] * X[] * df[{d A}, {A}] * cf[{d A}, {A}] * Dof{d A}, {A} ];
                 In Steel; Jacobian JPl; Integration Gs; }
      Galerkin { JacNL [ 2*dnu[Bf[{d A}, {A}]] * X[] * df[{d A}, {A}] * cf[{d A}, {A}] * Dof{A}, {d A} ];
                 In Steel; Jacobian JPl; Integration Gs; }
      Galerkin { JacNL [ 2*dnu[Bf[{d A}, {A}]] * X[] * df[{d A}, {A}]^2 * Dof{A}, {A} ];
                 In Steel; Jacobian JPl; Integration Gs; }
      EndIf
      Galerkin { [ -J * X[], {A} ]; In Coil; Jacobian JPl; Integration Gs; }
    }
  }
  { Name Shell; Type FemEquation;
    Quantity { { Name s; Type Local; NameOfSpace Hs; } }
    Equation { Galerkin { [ Dof{d s}, {d s} ]; In Vol; Jacobian JPl; Integration Gs; } }
  }
  { Name Both; Type FemEquation;   // for post-processing A and s together
    Quantity { { Name A; Type Local; NameOfSpace Ha; } { Name s; Type Local; NameOfSpace Hs; } }
    Equation { }
  }
}

Resolution {
  { Name MagSta;
    System { { Name A; NameOfFormulation MagSta; } { Name S; NameOfFormulation Shell; } }
    Operation {
      If(NL == 0)
        Generate[A]; Solve[A];
      Else
        IterativeLoop[80, 1e-9, 1] { GenerateJac[A]; SolveJac[A]; }
      EndIf
      Generate[S]; Solve[S];
      SaveSolution[A]; SaveSolution[S];
    }
  }
}

PostProcessing {
  { Name Post; NameOfFormulation Both;
    PostQuantity {
      { Name b; Value { Local { [ Bf[{d A}, {A}] ]; In Vol; Jacobian JPl; } } }
      { Name vol; Value { Integral { [ 2*Pi*X[] ]; In Vol; Jacobian JPl; Integration Gs; } } }
      // lambda = N/S_coil * int 2 pi r A dr dz
      { Name lambda; Value { Integral { [ Nturns/Scoil * 2*Pi*X[] * {A} ]; In Coil; Jacobian JPl; Integration Gs; } } }
      // 1/2 int J A dV (= the linear co-energy = energy)
      { Name jia; Value { Integral { [ 0.5*J*2*Pi*X[]*{A} ]; In Coil; Jacobian JPl; Integration Gs; } } }
      // force on the plate, eggshell MST: F_z = - int (T . grad s)_z dV over the air (mu0)
      { Name fz; Value { Integral {
          [ -2*Pi*X[]*nu0*( CompY[Bf[{d A}, {A}]]*(Bf[{d A}, {A}]*{d s}) - 0.5*SquNorm[Bf[{d A}, {A}]]*CompY[{d s}] ) ];
          In AirLike; Jacobian JPl; Integration Gs; } } }
    }
  }
}

PostOperation {
  { Name Post; NameOfPostProcessing Post;
    Operation {
      Print[ b, OnPoint{1e-6, 1.95e-3, 0}, Format Table, File "out_baxis.txt" ];
      Print[ vol[Vol], OnGlobal, Format Table, File "out_vol.txt" ];
      Print[ lambda[Coil], OnGlobal, Format Table, File "out_lambda.txt" ];
      Print[ jia[Coil], OnGlobal, Format Table, File "out_jia.txt" ];
      Print[ fz[AirLike], OnGlobal, Format Table, File "out_fz.txt" ];
    }
  }
}
