! Emergency-stop-button assembly of thesis section 5.3.3, as tasks/estop_button.mod, with the
! blind hole's axis as a one-sided limit (section 6.2.2) instead of a hard coordinate:
!   skill 1 free-space move to the button picking position  "222111"
!   skill 2 button picking from the dispenser (peg in a blind hole along z): x y rx ry hard,
!           z and the rotation about the hole axis soft  "331331"
! In skill 2 the firmware may relax z when the danger reaches CDF_med (section 3.3), so the
! gripper can evade along the hole axis; the bottom of the hole is a lower bound on z that
! the firmware's limits file or scenario gives ([[limit]] arm = "right", skill = 2, coordinate = "z",
! docs/skill-limits.md). Targets as in estop_button.mod: robot base frame, mm, gripper down.
MODULE T_ROB_R
  CONST robtarget above_dispenser := [[420, -260, 220], [0, 0, 1, 0]];
  CONST robtarget pick_approach := [[420, -260, 130], [0, 0, 1, 0]];
  CONST robtarget button_grasp := [[420, -260, 95], [0, 0, 1, 0]];
  CONST robtarget button_out := [[420, -260, 160], [0, 0, 1, 0]];

  PROC main()
    ! Skill 1: free-space movement from the start pose to the picking position.
    constType := "222111";
    activateCollAvSystem;
    WaitUntil taskStart;
    MoveJ above_dispenser, v300, z50, tool0;
    MoveL pick_approach, v100, fine, tool0;

    ! Skill 2: pick the button out of the dispenser hole; z may move up, never below the
    ! hole's bottom.
    constType := "331331";
    robTransReq := TRUE;
    WaitUntil robTransAll;
    robTransAll := FALSE;
    MoveL button_grasp, v20, fine, tool0;
    WaitTime 0.5;  ! gripper closes
    MoveL button_out, v20, fine, tool0;

    robTaskCompl := TRUE;
  ENDPROC
ENDMODULE
