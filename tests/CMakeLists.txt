# Every test folder is added automatically; each labels its tests by room.
safetrack_add_all_subdirectories()
