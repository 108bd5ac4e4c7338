<robot name="bad"><link name="a"/
