//! The Hub: the robot client's entry point (/CAIR_hub), fanning out to the Dialogue and Plan Managers.
