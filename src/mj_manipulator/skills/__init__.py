"""Skills: manipulation tasks with recovery.

``RobotBase`` is what task code and scenarios talk to (``pickup``, ``place``, ``go_home``,
``find_objects``, ``holding``); ``primitives`` implements those as staged attempts whose
failures are recorded and recovered from (its stages live in ``primitive_steps``, its
vocabulary in ``primitive_types``); ``motion_goals`` holds the grasp and placement goals the
primitives share with the behaviour-tree nodes; grasp sources turn catalog objects into grasp
and placement TSRs; ``run_report`` judges a finished run from the simulation state.
"""
