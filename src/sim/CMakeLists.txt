# The mechatronic simulation (issue 4) lives here.
