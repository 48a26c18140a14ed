<?xml version=2 0.1?xml version=b1.sion=b5.<?l ver<?xml version="1.0"?>
<robot name="arm">
 ˜˜˜˜˜˜˜˜˜˜˜˜˜˜˜˜"˜˜˜˜š˜˜.b1.<?xml version=?xml version=b1.<?xml version="?x<?xml ve˜˜˜˜˜˜˜˜˜˜˜˜n=1 ˜˜˜˜˜˜œ˜˜˜˜˜1.#?xmlersion="?x<?xml version="l v˜˜˜˜˜ÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿ/visual><nt linersibboòxk