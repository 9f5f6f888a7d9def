! Emergency-stop-button assembly, the two skills of thesis section 5.3.3 (the thesis splits
! the whole assembly into 11 skills; it analyses these two, on the right arm):
!   skill 1 free-space move to the button picking position  "222111"
!   skill 2 button picking from the dispenser (peg in a blind hole along z): x y z rx ry
!           hard, rotation about the hole axis soft         "333331"
! Targets: robot base frame (x forward, y to the robot's left, z up), mm; the gripper points
! down (quaternion [0, 0, 1, 0]). The dispenser hole axis is vertical.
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

    ! Skill 2: pick the button out of the dispenser hole.
    constType := "333331";
    robTransReq := TRUE;
    WaitUntil robTransAll;
    robTransAll := FALSE;
    MoveL button_grasp, v20, fine, tool0;
    WaitTime 0.5;  ! gripper closes
    MoveL button_out, v20, fine, tool0;

    robTaskCompl := TRUE;
  ENDPROC
ENDMODULE
