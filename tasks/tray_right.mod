! Dual-arm tray pick and place of thesis section 6.4 (Fig. 6.4), right arm (T_ROB_R).
! Run together with tray_left.mod. Three skills:
!   skill 1 approach the tray, each arm on its own          "222111"
!   skill 2 joint lift and move of the tray: position skill, tray level (rx ry hard),
!           rz soft; the arms' relative pose is hard         "222331" rel "333333"
!   skill 3 return, each arm on its own                     "222111"
! Targets: robot base frame (x forward, y to the robot's left, z up), mm; grippers point
! down (quaternion [0, 0, 1, 0]). The tray lies centred at x = 400, y = 0 with its handles
! 300 mm apart; it is lifted by 150 mm and set down 50 mm nearer and 100 mm to the left.
MODULE T_ROB_R
  CONST jointtarget home := [[0, -130, 135, 30, 0, 40, 0]];
  CONST robtarget pre_grasp := [[400, -150, 150], [0, 0, 1, 0]];
  CONST robtarget grasp := [[400, -150, 60], [0, 0, 1, 0]];
  CONST robtarget lifted := [[400, -150, 210], [0, 0, 1, 0]];
  CONST robtarget carried := [[350, -50, 210], [0, 0, 1, 0]];
  CONST robtarget set_down := [[350, -50, 60], [0, 0, 1, 0]];
  CONST robtarget retreat := [[350, -50, 150], [0, 0, 1, 0]];
  VAR syncident sync_grasped;
  VAR syncident sync_lift_on;
  VAR syncident sync_lift_off;
  VAR syncident sync_released;
  PERS tasks both_arms{2} := [["T_ROB_L"], ["T_ROB_R"]];

  PROC main()
    ! Skill 1: approach the tray handle.
    constType := "222111";
    activateCollAvSystem;
    WaitUntil taskStart;
    MoveJ pre_grasp, v200, z20, tool0;
    MoveL grasp, v50, fine, tool0;
    WaitTime 0.3;  ! gripper closes
    WaitSyncTask sync_grasped, both_arms;

    ! Skill 2: lift and move the tray together with the left arm.
    constType := "222331";
    relType := "333333";
    robTransReq := TRUE;
    WaitUntil robTransAll;
    robTransAll := FALSE;
    SyncMoveOn sync_lift_on, both_arms;
    MoveL lifted \ID:=10, v50, z10, tool0;
    MoveL carried \ID:=20, v50, z10, tool0;
    MoveL set_down \ID:=30, v50, fine, tool0;
    SyncMoveOff sync_lift_off;
    WaitTime 0.3;  ! gripper opens
    WaitSyncTask sync_released, both_arms;

    ! Skill 3: return.
    constType := "222111";
    robTransReq := TRUE;
    WaitUntil robTransAll;
    robTransAll := FALSE;
    MoveL retreat, v100, z20, tool0;
    MoveAbsJ home, v200, fine, tool0;

    deactivateCollAvSystem;
  ENDPROC
ENDMODULE
