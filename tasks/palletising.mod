! Palletising task of thesis section 2.5 (Figs. 2.10-2.14), on the left arm.
! The robot approaches the first table, inserts the lifting forks under the load along +x,
! lifts the load and carries it to the second table, de-inserts the forks along -x and
! returns home. Five skills, one per change of constraint relevance (section 2.5.2):
!   skill 1 approach       "222111"  position skill, orientation soft
!   skill 2 insertion      "233333"  x (insertion axis) skill, everything else hard
!   skill 3 displacement   "222331"  position skill, rx ry hard (load level), rz soft
!   skill 4 de-insertion   "233333"  as the insertion
!   skill 5 return home    "222111"  as the approach
! Targets: robot base frame (x forward, y to the robot's left, z up), mm; the forks point
! along +x (tool z axis along base x: quaternion [cos 45deg, 0, sin 45deg, 0]).
MODULE T_ROB_L
  CONST jointtarget home := [[0, -130, -135, 30, 0, 40, 0]];
  CONST robtarget pre_insert := [[350, 250, 80], [0.7071068, 0, 0.7071068, 0]];
  CONST robtarget inserted := [[450, 250, 80], [0.7071068, 0, 0.7071068, 0]];
  CONST robtarget lifted := [[450, 250, 150], [0.7071068, 0, 0.7071068, 0]];
  CONST robtarget over_table_b := [[450, 420, 150], [0.7071068, 0, 0.7071068, 0]];
  CONST robtarget placed := [[450, 420, 80], [0.7071068, 0, 0.7071068, 0]];
  CONST robtarget withdrawn := [[350, 420, 80], [0.7071068, 0, 0.7071068, 0]];

  PROC main()
    ! Skill 1: approach the forks insertion pose (free space).
    constType := "222111";
    activateCollAvSystem;
    WaitUntil taskStart;
    MoveJ pre_insert, v200, z20, tool0;

    ! Skill 2: insert the forks under the load (prismatic pair along x).
    constType := "233333";
    robTransReq := TRUE;
    WaitUntil robTransAll;
    robTransAll := FALSE;
    MoveL inserted, v50, fine, tool0;

    ! Skill 3: lift and carry the load to the second table, keeping it level.
    constType := "222331";
    robTransReq := TRUE;
    WaitUntil robTransAll;
    robTransAll := FALSE;
    MoveL lifted, v100, z10, tool0;
    MoveL over_table_b, v100, z10, tool0;
    MoveL placed, v50, fine, tool0;

    ! Skill 4: de-insert the forks.
    constType := "233333";
    robTransReq := TRUE;
    WaitUntil robTransAll;
    robTransAll := FALSE;
    MoveL withdrawn, v50, fine, tool0;

    ! Skill 5: return to the home position.
    constType := "222111";
    robTransReq := TRUE;
    WaitUntil robTransAll;
    robTransAll := FALSE;
    MoveAbsJ home, v200, fine, tool0;

    robTaskCompl := TRUE;
  ENDPROC
ENDMODULE
