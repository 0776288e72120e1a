"""A wearer's session: one folder per wearer and day (signal check, calibration, training,
operating point, voice enrolment, runs, report), resumable step by step (`brave session`)."""
